#include "pipeline/eval/point_grid.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <stdexcept>

namespace echosight {

std::uint64_t PointGrid::key(std::int64_t x, std::int64_t y, std::int64_t z) const noexcept {
  // 21 bits per axis (+-1e6 cells: +-2 km at 2 mm), offset to unsigned.
  constexpr std::int64_t kOff = 1 << 20;
  return (static_cast<std::uint64_t>(x + kOff) & 0x1fffff) |
         ((static_cast<std::uint64_t>(y + kOff) & 0x1fffff) << 21) |
         ((static_cast<std::uint64_t>(z + kOff) & 0x1fffff) << 42);
}

PointGrid::PointGrid(const std::vector<Eigen::Vector3d>& points, double cell_m) : cell_(cell_m) {
  if (!(cell_m > 0)) throw std::invalid_argument("PointGrid: cell must be > 0");
  if (points.size() >= std::numeric_limits<std::uint32_t>::max())
    throw std::invalid_argument("PointGrid: too many points");
  std::vector<std::uint64_t> keys(points.size());
  for (std::size_t i = 0; i < points.size(); ++i) {
    const Eigen::Vector3d c = (points[i] / cell_).array().floor();
    keys[i] = key(static_cast<std::int64_t>(c.x()), static_cast<std::int64_t>(c.y()),
                  static_cast<std::int64_t>(c.z()));
  }
  std::vector<std::uint32_t> order(points.size());
  std::iota(order.begin(), order.end(), 0u);
  std::sort(order.begin(), order.end(), [&](auto a, auto b) { return keys[a] < keys[b]; });
  points_.reserve(points.size());
  ids_.reserve(points.size());
  for (std::size_t i = 0; i < order.size(); ++i) {
    const std::uint64_t k = keys[order[i]];
    if (i == 0 || k != keys[order[i - 1]])
      cells_[k] = {static_cast<std::uint32_t>(i), static_cast<std::uint32_t>(i)};
    cells_[k].second = static_cast<std::uint32_t>(i + 1);
    points_.push_back(points[order[i]]);
    ids_.push_back(order[i]);
  }
}

double PointGrid::nearest(const Eigen::Vector3d& q, double max_m, std::int64_t* index) const {
  const Eigen::Vector3d c = (q / cell_).array().floor();
  const std::int64_t cx = static_cast<std::int64_t>(c.x()), cy = static_cast<std::int64_t>(c.y()),
                     cz = static_cast<std::int64_t>(c.z());
  const int rings = static_cast<int>(std::ceil(max_m / cell_)) + 1;
  double best2 = std::numeric_limits<double>::infinity();
  std::int64_t best = -1;
  for (int r = 0; r <= rings; ++r) {
    for (int dx = -r; dx <= r; ++dx)
      for (int dy = -r; dy <= r; ++dy)
        for (int dz = -r; dz <= r; ++dz) {
          if (std::max({std::abs(dx), std::abs(dy), std::abs(dz)}) != r) continue;  // shell only
          auto it = cells_.find(key(cx + dx, cy + dy, cz + dz));
          if (it == cells_.end()) continue;
          for (std::uint32_t i = it->second.first; i < it->second.second; ++i) {
            const double d2 = (points_[i] - q).squaredNorm();
            if (d2 < best2) {
              best2 = d2;
              best = i;
            }
          }
        }
    // Every point not yet seen is at least r * cell away (outside the searched cube).
    if (best >= 0 && std::sqrt(best2) <= r * cell_) break;
  }
  const double d = std::sqrt(best2);
  if (d > max_m) {
    if (index) *index = -1;
    return std::numeric_limits<double>::infinity();
  }
  if (index) *index = ids_[static_cast<std::size_t>(best)];
  return d;
}

}  // namespace echosight
