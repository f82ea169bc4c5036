#include "inference/completion/point_grid.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace echosight::completion {

namespace {
constexpr int kMaxCellsPerAxis = 128;
// Cells a grid of n points may need: about n / 2 for a full box, up to (2 x 129)^2 for a flat
// one (one axis a single cell); beyond it assign() coarsens the cells.
std::size_t cell_room(std::size_t n) {
  const std::size_t flat = 2 * (kMaxCellsPerAxis + 1) * (kMaxCellsPerAxis + 1);
  return std::min<std::size_t>(4 * n + flat,
                               std::size_t(kMaxCellsPerAxis) * kMaxCellsPerAxis * kMaxCellsPerAxis);
}
}  // namespace

PointGrid::PointGrid(const std::vector<Eigen::Vector3f>& points) : PointGrid(points.size()) {
  assign(points.data(), points.size());
}

PointGrid::PointGrid(std::size_t capacity) {
  points_.reserve(capacity);
  original_.reserve(capacity);
  cell_idx_.reserve(capacity);
  start_.reserve(cell_room(capacity) + 1);
  fill_.reserve(cell_room(capacity));
}

void PointGrid::assign(const Eigen::Vector3f* points, std::size_t n) noexcept {
  points_.clear();
  original_.clear();
  if (n == 0) return;
  // Beyond the capacity the vectors would grow; a caller with a fixed capacity never asks.
  Eigen::Vector3f lo = points[0], hi = points[0];
  for (std::size_t i = 0; i < n; ++i) {
    lo = lo.cwiseMin(points[i]);
    hi = hi.cwiseMax(points[i]);
  }
  const Eigen::Vector3f ext = (hi - lo).cwiseMax(1e-6f);
  // Cell edge for about 2 points per cell of the box, at most 128 cells per axis.
  const double volume = static_cast<double>(ext.x()) * ext.y() * ext.z();
  float cell = static_cast<float>(std::cbrt(volume * 2.0 / static_cast<double>(n)));
  cell = std::max({cell, ext.maxCoeff() / float(kMaxCellsPerAxis), 1e-6f});
  std::size_t cells = 0;
  for (;; cell *= 1.25f) {
    for (int a = 0; a < 3; ++a)
      dims_[a] = std::clamp(static_cast<int>(ext[a] / cell) + 1, 1, kMaxCellsPerAxis);
    cells = static_cast<std::size_t>(dims_[0]) * dims_[1] * dims_[2];
    if (cells + 1 <= start_.capacity()) break;
  }
  lo_ = lo;
  cell_ = cell;
  cell_idx_.resize(n);
  start_.assign(cells + 1, 0);
  for (std::size_t i = 0; i < n; ++i) {
    const auto& p = points[i];
    cell_idx_[i] = static_cast<std::uint32_t>(
        (static_cast<std::size_t>(cell_of(p.z(), 2)) * dims_[1] + cell_of(p.y(), 1)) * dims_[0] +
        cell_of(p.x(), 0));
    ++start_[cell_idx_[i] + 1];
  }
  for (std::size_t c = 0; c < cells; ++c) start_[c + 1] += start_[c];
  fill_.assign(start_.begin(), start_.end() - 1);
  points_.resize(n);
  original_.resize(n);
  for (std::size_t i = 0; i < n; ++i) {
    const std::uint32_t at = fill_[cell_idx_[i]]++;
    points_[at] = points[i];
    original_[at] = static_cast<std::uint32_t>(i);
  }
}

int PointGrid::cell_of(float x, int axis) const noexcept {
  const float f = std::floor((x - lo_[axis]) / cell_);
  if (!(f >= 0)) return 0;  // also NaN
  return std::min(static_cast<int>(std::min(f, 1e6f)), dims_[axis] - 1);
}

namespace {

// Calls visit(cell) for every cell of Chebyshev distance exactly r from (cx, cy, cz).
template <class F>
void for_shell(const int* dims, int cx, int cy, int cz, int r, F&& visit) {
  for (int z = std::max(0, cz - r); z <= std::min(dims[2] - 1, cz + r); ++z)
    for (int y = std::max(0, cy - r); y <= std::min(dims[1] - 1, cy + r); ++y) {
      const bool edge = std::abs(z - cz) == r || std::abs(y - cy) == r;
      const std::size_t row = (static_cast<std::size_t>(z) * dims[1] + y) * dims[0];
      if (edge) {
        for (int x = std::max(0, cx - r); x <= std::min(dims[0] - 1, cx + r); ++x) visit(row + x);
      } else {
        if (cx - r >= 0) visit(row + (cx - r));
        if (cx + r < dims[0]) visit(row + (cx + r));
      }
    }
}

}  // namespace

float PointGrid::nearest(const Eigen::Vector3f& q, std::uint32_t* index) const noexcept {
  float best = std::numeric_limits<float>::infinity();
  std::uint32_t arg = 0;
  if (points_.empty()) return best;
  const int cx = cell_of(q.x(), 0), cy = cell_of(q.y(), 1), cz = cell_of(q.z(), 2);
  const int rmax = std::max({dims_[0], dims_[1], dims_[2]});
  for (int r = 0; r <= rmax; ++r) {
    for_shell(dims_, cx, cy, cz, r, [&](std::size_t c) {
      for (std::uint32_t i = start_[c]; i < start_[c + 1]; ++i) {
        const float d = (points_[i] - q).squaredNorm();
        if (d < best) {
          best = d;
          arg = original_[i];
        }
      }
    });
    const float bound = static_cast<float>(r) * cell_;
    if (best <= bound * bound) break;
  }
  if (index) *index = arg;
  return best;
}

bool PointGrid::any_within(const Eigen::Vector3f& q, float r2) const noexcept {
  if (points_.empty() || !(r2 >= 0)) return false;
  const int cx = cell_of(q.x(), 0), cy = cell_of(q.y(), 1), cz = cell_of(q.z(), 2);
  // A point in shell s is at least (s - 1) cells from q: shells past sqrt(r2) / cell + 1 cannot
  // hold one within reach.
  const int rmax = std::max({dims_[0], dims_[1], dims_[2]});
  const int reach = static_cast<int>(std::min(std::sqrt(r2) / cell_, static_cast<float>(rmax))) + 1;
  bool found = false;
  for (int r = 0; r <= std::min(reach, rmax) && !found; ++r)
    for_shell(dims_, cx, cy, cz, r, [&](std::size_t c) {
      for (std::uint32_t i = start_[c]; i < start_[c + 1] && !found; ++i)
        found = (points_[i] - q).squaredNorm() <= r2;
    });
  return found;
}

void PointGrid::k_nearest(const Eigen::Vector3f& q, std::size_t k, std::vector<float>* sq_dists,
                          std::uint32_t skip) const {
  sq_dists->clear();
  if (points_.empty() || k == 0) return;
  const int cx = cell_of(q.x(), 0), cy = cell_of(q.y(), 1), cz = cell_of(q.z(), 2);
  const int rmax = std::max({dims_[0], dims_[1], dims_[2]});
  // Max-heap of the k best so far.
  for (int r = 0; r <= rmax; ++r) {
    for_shell(dims_, cx, cy, cz, r, [&](std::size_t c) {
      for (std::uint32_t i = start_[c]; i < start_[c + 1]; ++i) {
        if (original_[i] == skip) continue;
        const float d = (points_[i] - q).squaredNorm();
        if (sq_dists->size() < k) {
          sq_dists->push_back(d);
          std::push_heap(sq_dists->begin(), sq_dists->end());
        } else if (d < sq_dists->front()) {
          std::pop_heap(sq_dists->begin(), sq_dists->end());
          sq_dists->back() = d;
          std::push_heap(sq_dists->begin(), sq_dists->end());
        }
      }
    });
    const float bound = static_cast<float>(r) * cell_;
    if (sq_dists->size() == k && sq_dists->front() <= bound * bound) break;
  }
  std::sort_heap(sq_dists->begin(), sq_dists->end());
}

}  // namespace echosight::completion
