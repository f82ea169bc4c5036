#include "inference/completion/object_completer.h"

#include <algorithm>
#include <stdexcept>

#include "inference/completion/projection.h"

namespace echosight::completion {

namespace {
const MvpccKernel& checked(const std::unique_ptr<MvpccKernel>& k) {
  if (!k) throw std::invalid_argument("ObjectCompleter: no completion kernel");
  return *k;
}
}  // namespace

ObjectCompleter::ObjectCompleter(std::unique_ptr<MvpccKernel> kernel, std::size_t max_input,
                                 const BackProjectOptions& back, const SymmetryOptions& symmetry)
    : kernel_(std::move(kernel)),
      rig_(checked(kernel_).spec().size, kernel_->spec().size),
      input_(std::max<std::size_t>(max_input, 1)),
      in_views_(kernel_->spec().size, kernel_->spec().size),
      out_views_(kernel_->spec().size, kernel_->spec().size),
      depth_(in_views_.pixel_count()),
      back_(in_views_.views, in_views_.height, in_views_.width, back,
            back.keep_input ? input_.size() : 0),
      symmetry_(symmetry.enabled
                    ? std::make_unique<SymmetryFusion>(symmetry, input_.size(),
                                                       in_views_.pixel_count() + input_.size())
                    : nullptr),
      out_(symmetry_ ? symmetry_->max_output()
                     : in_views_.pixel_count() + (back.keep_input ? input_.size() : 0)),
      input_labels_(input_.size()),
      input_grid_(input_.size()),
      measured_(out_.size()),
      out_labels_(out_.size()) {
  if (in_views_.views != kernel_->spec().views)
    throw std::invalid_argument("ObjectCompleter: the network has " +
                                std::to_string(kernel_->spec().views) + " views, the rig " +
                                std::to_string(in_views_.views));
}

std::size_t ObjectCompleter::complete(const float* xyz, std::size_t n, CompletionStats* stats,
                                      const std::uint8_t* labels) noexcept {
  if (stats) *stats = CompletionStats{};
  if (n == 0) return 0;
  Eigen::Vector3f lo = Eigen::Map<const Eigen::Vector3f>(xyz), hi = lo;
  for (std::size_t i = 1; i < n; ++i) {
    const Eigen::Map<const Eigen::Vector3f> p(xyz + 3 * i);
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
  }
  // The dataset's frame (training_pairs.cpp): bounding-box centre, scale 2 x half-diagonal.
  const Eigen::Vector3f centre = 0.5f * (lo + hi);
  const float scale = std::max((hi - lo).norm(), 1e-9f);
  const std::size_t stride = (n + input_.size() - 1) / input_.size();
  std::size_t used = 0;
  for (std::size_t i = 0; i < n; i += stride) {
    input_labels_[used] = labels ? labels[i] : 0;
    input_[used++] = (Eigen::Map<const Eigen::Vector3f>(xyz + 3 * i) - centre) / scale;
  }
  const std::size_t m = run(used, stats);
  if (stats) stats->input = n;
  mark(used, m, labels != nullptr);
  for (std::size_t i = 0; i < m; ++i) out_[i] = out_[i] * scale + centre;
  return m;
}

std::size_t ObjectCompleter::complete_normalised(const Eigen::Vector3f* pts, std::size_t n,
                                                 CompletionStats* stats) noexcept {
  if (stats) *stats = CompletionStats{};
  if (n == 0) return 0;
  const std::size_t stride = (n + input_.size() - 1) / input_.size();
  std::size_t used = 0;
  for (std::size_t i = 0; i < n; i += stride) input_[used++] = pts[i];
  const std::size_t m = run(used, stats);
  if (stats) stats->input = n;
  mark(used, m, false);
  return m;
}

void ObjectCompleter::mark(std::size_t used, std::size_t m, bool labelled) noexcept {
  input_grid_.assign(input_.data(), used);
  // The fusion and keep_input copy input points unchanged: measured means "is one", not "is
  // near one" (an inferred point within a hair of a measured one stays inferred).
  constexpr float kSame = 1e-12f;
  for (std::size_t i = 0; i < m; ++i) {
    std::uint32_t k = 0;
    const float d2 = input_grid_.nearest(out_[i], &k);
    measured_[i] = d2 <= kSame ? 1 : 0;
    out_labels_[i] = labelled && k < used ? input_labels_[k] : 0;
  }
}

std::size_t ObjectCompleter::run(std::size_t used, CompletionStats* stats) noexcept {
  project_points_into(rig_, input_.data(), used, 0, &in_views_, depth_.data());
  kernel_->run(in_views_.data.data(), out_views_.data.data());
  BackProjectStats b;
  const std::size_t m =
      back_.run(out_views_, &b, input_.data(), back_.options().keep_input ? used : 0);
  SymmetryStats sym;
  std::size_t n = m;
  if (symmetry_) {
    n = symmetry_->run(out_views_, rig_, input_.data(), used, back_.points(), m, &sym);
    std::copy(symmetry_->points(), symmetry_->points() + n, out_.begin());
  } else {
    std::copy(back_.points(), back_.points() + m, out_.begin());
  }
  if (stats) {
    stats->symmetry = sym;
    stats->used = used;
    stats->output = n;
    stats->back = b;
  }
  return n;
}

}  // namespace echosight::completion
