#pragma once
// Symmetry-guided completion: the mirror baseline's reflections of the measured points
// (mirror_symmetry.h), kept only where the completion network's inpainted views agree, plus the
// network's own points where neither a measured point nor a kept reflection lies within `gap`.
// Why: the network gets an object's silhouettes right long before its depths (docs/completion.md:
// its own points are about 20 % within the F-score's threshold), while a reflection carries the
// measured side's depths over to the unseen side exactly - where the plane is right and the
// object symmetric. Where they are not, a reflection lands off the object, and the network's
// silhouettes show that: a reflection is kept when, in every view, it projects onto (or within
// `hull_tolerance` pixels of) the network's foreground - inside the visual hull of the inpainted
// views. The network's points then fill what the reflections leave open (a hole of at least
// `gap`), which is where the Chamfer distance gains most.
// depth_margin > 0 adds a free-space test (off by default; docs/completion.md measures it): a
// reflection lying in front of the depth the network wrote near its pixel by more than the
// margin, in some view, is dropped. Not kept: the network's depths are too far off for it at
// every margin from 0.03 to 0.1.
// Contract: sized once for the largest input and network clouds; run() then allocates nothing,
// noexcept, one thread at a time.
#include <Eigen/Core>
#include <vector>

#include "inference/completion/mirror_symmetry.h"
#include "inference/completion/multi_view.h"
#include "inference/completion/point_grid.h"
#include "inference/completion/view_rig.h"

namespace echosight::completion {

struct SymmetryOptions {
  bool enabled = true;
  MirrorOptions mirror;                    // the mirror_symmetry baseline's search
  int hull_tolerance = 1;                  // pixels
  float threshold = kForegroundThreshold;  // foreground test on the inpainted views
  float gap = 0.1f;        // normalised units (the input's bounding-box diagonal is 1)
  float depth_margin = 0;  // normalised units; 0: no free-space test
  // Planes tried (the search's best directions, at least 15 deg apart): the one whose
  // reflections the inpainted views confirm most is used. At most kMaxCandidates.
  int candidates = 1;
  static constexpr int kMaxCandidates = 8;
};

struct SymmetryStats {
  SymmetryPlane plane;            // the plane used
  std::size_t candidate = 0;      // its rank in the search (0: the search's best)
  std::size_t reflections = 0;    // = the measured points used
  std::size_t off_hull = 0;       // reflections outside the inpainted views' visual hull
  std::size_t in_free_space = 0;  // reflections before the inpainted surface (depth_margin)
  std::size_t kept = 0;           // reflections in the output
  std::size_t network_added = 0;  // network points in the output
};

class SymmetryFusion {
 public:
  SymmetryFusion(const SymmetryOptions& options, std::size_t max_input, std::size_t max_network);
  // input[0, n_input): measured points; network[0, n_network): the network's completed cloud
  // (with or without the input); views: the network's inpainted views, of rig's shape. The
  // output, points()[0, returned): the input, its kept reflections, the added network points.
  // Counts beyond the sizes given at construction are cut to them.
  std::size_t run(const MultiView& views, const ViewRig& rig, const Eigen::Vector3f* input,
                  std::size_t n_input, const Eigen::Vector3f* network, std::size_t n_network,
                  SymmetryStats* stats = nullptr) noexcept;
  const Eigen::Vector3f* points() const noexcept { return out_.data(); }
  std::size_t max_output() const noexcept { return out_.size(); }
  const SymmetryOptions& options() const noexcept { return options_; }

 private:
  // 0: confirmed; 1: off the visual hull; 2: in free space.
  int judge(const MultiView& views, const ViewRig& rig, const Eigen::Vector3f& p) const noexcept;

  SymmetryOptions options_;
  std::size_t max_input_, max_network_;
  MirrorSearch search_;
  PointGrid grid_;
  std::vector<Eigen::Vector3f> out_;
};

}  // namespace echosight::completion
