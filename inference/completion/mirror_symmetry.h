#pragma once
// The non-learned completion baseline: mirror the partial cloud about its best symmetry plane
// and add the mirror image (man-made objects - hulls, airframes - are mostly mirror-symmetric,
// and a sonar sees one side). Objects lie on the seabed with z up, so by default the plane is
// vertical (`vertical`: normals in the xy plane); without that prior a flat object's best
// "symmetry" is its own mid-plane, which reflects it onto itself and adds nothing. Best plane:
// over candidate normals (`directions` evenly spread on the half-circle, or, not vertical, a
// Fibonacci half-sphere plus the input's three principal axes) and offsets along each normal from
// the centroid (`offsets` steps over +-`max_offset` x the cloud's RMS radius), the plane that maps
// the most points of a subsample non-trivially (moved by more than 2 tau) to within tau of the
// input, tau = 2 % of the input's bounding-box diagonal - reflections landing in empty space are
// not penalised, as that is where the missing part is; then a local refinement of the
// winner. Deterministic (no random numbers).
// Contract: the free functions allocate (evaluation side); a MirrorSearch is sized once for a
// number of points and then finds planes without allocating (the completion worker). Both give
// the same plane for the same points.
#include <Eigen/Core>
#include <vector>

#include "inference/completion/point_grid.h"

namespace echosight::completion {

struct SymmetryPlane {
  Eigen::Vector3f normal{0, 1, 0};  // unit
  float offset = 0;                 // plane: normal . x = offset
  float cost = 0;                   // minus the supported share of the subsample
};

struct MirrorOptions {
  bool vertical = true;
  int directions = 128;
  int offsets = 13;
  float max_offset = 0.3f;
  std::size_t subsample = 256;
};

class MirrorSearch {
 public:
  MirrorSearch(const MirrorOptions& options, std::size_t max_points);
  // The best plane of points[0, n) (n at most max_points; more are ignored). No allocation.
  SymmetryPlane find(const Eigen::Vector3f* points, std::size_t n) noexcept;
  // The best planes of up to k directions at least 15 deg apart, each refined, best first, into
  // out[0, returned); the first is find()'s. No allocation.
  std::size_t find_candidates(const Eigen::Vector3f* points, std::size_t n, SymmetryPlane* out,
                              std::size_t k) noexcept;
  const MirrorOptions& options() const noexcept { return options_; }
  std::size_t max_points() const noexcept { return max_points_; }

 private:
  float cost(const SymmetryPlane& plane, float tau, float beat) const noexcept;
  SymmetryPlane refine(SymmetryPlane plane, float rms, float tau) const noexcept;

  MirrorOptions options_;
  std::size_t max_points_;
  std::vector<Eigen::Vector3f> normals_;
  std::vector<SymmetryPlane> per_direction_;
  std::vector<Eigen::Vector3f> sub_;
  PointGrid grid_;
};

SymmetryPlane best_symmetry_plane(const std::vector<Eigen::Vector3f>& points,
                                  const MirrorOptions& options = {});
Eigen::Vector3f reflect(const Eigen::Vector3f& p, const SymmetryPlane& plane);
// points + their reflections about the best plane.
std::vector<Eigen::Vector3f> mirror_complete(const std::vector<Eigen::Vector3f>& points,
                                             const MirrorOptions& options = {},
                                             SymmetryPlane* plane = nullptr);

}  // namespace echosight::completion
