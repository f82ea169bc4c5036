#include "inference/completion/symmetry_fusion.h"

#include <algorithm>
#include <limits>

namespace echosight::completion {

SymmetryFusion::SymmetryFusion(const SymmetryOptions& options, std::size_t max_input,
                               std::size_t max_network)
    : options_(options),
      max_input_(max_input),
      max_network_(max_network),
      search_(options.mirror, max_input),
      grid_(std::max<std::size_t>(1, 2 * max_input)),
      out_(std::max<std::size_t>(1, 2 * max_input + max_network)) {}

int SymmetryFusion::judge(const MultiView& views, const ViewRig& rig,
                          const Eigen::Vector3f& p) const noexcept {
  const int t = std::max(0, options_.hull_tolerance);
  int verdict = 0;
  for (int v = 0; v < views.views; ++v) {
    const PixelHit h = rig.project(v, p);
    if (!h.inside) return 1;
    const Camera& cam = rig.camera(v);
    bool seen = false;
    float nearest_surface = std::numeric_limits<float>::infinity();
    // Without the free-space test the first foreground pixel of the window settles the view.
    const bool first_settles = options_.depth_margin <= 0;
    for (int r = std::max(0, h.row - t);
         r <= std::min(views.height - 1, h.row + t) && !(seen && first_settles); ++r)
      for (int c = std::max(0, h.col - t); c <= std::min(views.width - 1, h.col + t); ++c) {
        if (!views.foreground(v, r, c, options_.threshold)) continue;
        seen = true;
        if (first_settles) break;
        const Eigen::Vector3f q = decode_xyz(views.at(v, r, c));
        nearest_surface = std::min(nearest_surface, (q - cam.position).dot(cam.forward));
      }
    if (!seen) return 1;
    if (options_.depth_margin > 0 && h.depth < nearest_surface - options_.depth_margin) verdict = 2;
  }
  return verdict;
}

std::size_t SymmetryFusion::run(const MultiView& views, const ViewRig& rig,
                                const Eigen::Vector3f* input, std::size_t n_input,
                                const Eigen::Vector3f* network, std::size_t n_network,
                                SymmetryStats* stats) noexcept {
  SymmetryStats s;
  n_input = std::min(n_input, max_input_);
  n_network = std::min(n_network, max_network_);
  std::size_t n = 0;
  for (std::size_t i = 0; i < n_input; ++i) out_[n++] = input[i];
  SymmetryPlane planes[SymmetryOptions::kMaxCandidates];
  const std::size_t k =
      search_.find_candidates(input, n_input, planes,
                              static_cast<std::size_t>(std::clamp(
                                  options_.candidates, 1, SymmetryOptions::kMaxCandidates)));
  std::size_t most = 0;
  for (std::size_t c = 0; k > 1 && c < k; ++c) {
    std::size_t confirmed = 0;
    for (std::size_t i = 0; i < n_input; ++i)
      confirmed += judge(views, rig, reflect(input[i], planes[c])) == 0;
    if (c == 0 || confirmed > most) {
      most = confirmed;
      s.candidate = c;
    }
  }
  s.plane = planes[s.candidate];
  s.reflections = n_input;
  for (std::size_t i = 0; i < n_input; ++i) {
    const Eigen::Vector3f q = reflect(input[i], s.plane);
    const int verdict = judge(views, rig, q);
    if (verdict == 0) out_[n++] = q;
    if (verdict == 1) ++s.off_hull;
    if (verdict == 2) ++s.in_free_space;
  }
  s.kept = n - n_input;
  if (n > 0) {
    grid_.assign(out_.data(), n);
    const float g2 = options_.gap * options_.gap;
    for (std::size_t i = 0; i < n_network; ++i)
      if (!grid_.any_within(network[i], g2)) out_[n++] = network[i];
  }
  s.network_added = n - n_input - s.kept;
  if (stats) *stats = s;
  return n;
}

}  // namespace echosight::completion
