#pragma once
// ObjectCompleter: one object's sparse, partial points in, a denser completed cloud out - the
// seed paper's completion step on the scanning computer, the same steps the evaluation tool
// scores: the normalised object frame from the input's bounding box (training_pairs.h step 6),
// at most max_input points of it (an even stride: the network was trained on 800 and 2500),
// the four XYZ views (project_points_into), the generator (MvpccKernel), back to points
// (BackProjector: erosion, merge, outlier removal), with `symmetry` the measured points'
// reflections that the inpainted views confirm and the network's points only in the gaps
// (symmetry_fusion.h), back to metres.
// Each output point is also marked measured (an input point itself, kept by keep_input or the
// symmetry fusion) or inferred, and given the part label of its nearest used input point when
// the input came with labels: what the glasses draw differently and colour by part.
// Contract: constructed on any thread (allocates every buffer from the kernel's spec and
// max_input); complete() on one thread at a time, noexcept, no heap allocation, no locks.
#include <Eigen/Core>
#include <cstdint>
#include <memory>
#include <vector>

#include "inference/completion/back_projection.h"
#include "inference/completion/multi_view.h"
#include "inference/completion/mvpcc_kernel.h"
#include "inference/completion/point_grid.h"
#include "inference/completion/symmetry_fusion.h"
#include "inference/completion/view_rig.h"

namespace echosight::completion {

struct CompletionStats {
  std::size_t input = 0;   // points given
  std::size_t used = 0;    // of them projected (after the stride)
  std::size_t output = 0;  // completed points
  BackProjectStats back;   // pixels and outliers of the back-projection
  SymmetryStats symmetry;  // with symmetry enabled
};

class ObjectCompleter {
 public:
  ObjectCompleter(std::unique_ptr<MvpccKernel> kernel, std::size_t max_input,
                  const BackProjectOptions& back = {}, const SymmetryOptions& symmetry = {});

  // xyz: n points (x y z interleaved, metres); labels: n part labels or null (then every
  // output label is 0). Returns the completed cloud's size; its points are points()[0, size),
  // metres, with measured()[0, size) and labels()[0, size). n == 0 gives 0.
  std::size_t complete(const float* xyz, std::size_t n, CompletionStats* stats = nullptr,
                       const std::uint8_t* labels = nullptr) noexcept;
  // The same on points already in the normalised frame (the evaluation tool's input): output
  // in that frame.
  std::size_t complete_normalised(const Eigen::Vector3f* pts, std::size_t n,
                                  CompletionStats* stats = nullptr) noexcept;

  const Eigen::Vector3f* points() const noexcept { return out_.data(); }
  // Per output point of the last call: 1 = one of the input points, 0 = inferred.
  const std::uint8_t* measured() const noexcept { return measured_.data(); }
  // Per output point of the last call: the label of the nearest used input point.
  const std::uint8_t* labels() const noexcept { return out_labels_.data(); }
  std::size_t max_output() const noexcept { return out_.size(); }
  std::size_t max_input() const noexcept { return input_.size(); }
  // The last call's views (network input and output), for pictures and tests.
  const MultiView& input_views() const noexcept { return in_views_; }
  const MultiView& output_views() const noexcept { return out_views_; }
  const MvpccSpec& spec() const noexcept { return kernel_->spec(); }

 private:
  std::size_t run(std::size_t used, CompletionStats* stats) noexcept;
  void mark(std::size_t used, std::size_t m, bool labelled) noexcept;

  std::unique_ptr<MvpccKernel> kernel_;
  ViewRig rig_;
  std::vector<Eigen::Vector3f> input_;  // normalised, at most max_input
  MultiView in_views_, out_views_;
  std::vector<float> depth_;
  BackProjector back_;
  std::unique_ptr<SymmetryFusion> symmetry_;  // null when disabled
  std::vector<Eigen::Vector3f> out_;
  std::vector<std::uint8_t> input_labels_;  // of input_[i]
  PointGrid input_grid_;                    // of input_, for mark()
  std::vector<std::uint8_t> measured_, out_labels_;
};

}  // namespace echosight::completion
