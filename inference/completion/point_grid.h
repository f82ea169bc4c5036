#pragma once
// Nearest-neighbour queries on a fixed point set through a uniform grid (about 2 points per
// cell): the exact nearest point and the k nearest, searching cell shells outwards until no
// unvisited cell can hold a nearer point (a point in shell r + 1 is at least r cells away). Used
// by the Chamfer / F-score metrics, statistical outlier removal and the mirror baseline.
// Contract: built once (allocates), or sized once for a capacity and refilled with assign()
// without allocating (the completion worker's outlier filter); queries are const, thread-safe,
// allocation-free for nearest() and for k_nearest() into a vector with room for k.
#include <Eigen/Core>
#include <cstdint>
#include <vector>

namespace echosight::completion {

class PointGrid {
 public:
  explicit PointGrid(const std::vector<Eigen::Vector3f>& points);
  // Room for `capacity` points; empty until assign().
  explicit PointGrid(std::size_t capacity);
  // The grid of points[0, n), replacing the previous set; no allocation when n <= the capacity
  // given at construction (a denser grid than fits is coarsened instead: queries stay exact).
  void assign(const Eigen::Vector3f* points, std::size_t n) noexcept;
  bool empty() const noexcept { return points_.empty(); }
  // Squared distance to the nearest point (infinity when empty); index in *index if given.
  float nearest(const Eigen::Vector3f& q, std::uint32_t* index = nullptr) const noexcept;
  // Whether some point lies within squared distance r2 of q (<= r2): nearest(q) <= r2, searching
  // only the cells that can hold such a point - far cheaper for a query in empty space.
  bool any_within(const Eigen::Vector3f& q, float r2) const noexcept;
  // The k nearest (ascending squared distances; fewer when the set is smaller). `skip`: an index
  // to leave out (the query itself), or UINT32_MAX.
  void k_nearest(const Eigen::Vector3f& q, std::size_t k, std::vector<float>* sq_dists,
                 std::uint32_t skip = UINT32_MAX) const;

 private:
  int cell_of(float x, int axis) const noexcept;
  std::vector<Eigen::Vector3f> points_;         // sorted by cell
  std::vector<std::uint32_t> original_;         // original index of each sorted point
  std::vector<std::uint32_t> start_;            // cell -> first sorted point, cells + 1 entries
  std::vector<std::uint32_t> cell_idx_, fill_;  // assign()'s scratch
  Eigen::Vector3f lo_{0, 0, 0};
  float cell_ = 1;
  int dims_[3] = {1, 1, 1};
};

}  // namespace echosight::completion
