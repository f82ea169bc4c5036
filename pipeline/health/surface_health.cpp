#include "pipeline/health/surface_health.h"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>

#include "pipeline/runtime/key_mix.h"

namespace echosight {

namespace {

std::int64_t cell_key(std::int32_t ix, std::int32_t iy) noexcept {
  return static_cast<std::int64_t>(
      (static_cast<std::uint64_t>(static_cast<std::uint32_t>(ix)) << 32) |
      static_cast<std::uint32_t>(iy));
}

constexpr const char* kNoPass = "no pass has ended yet";
constexpr const char* kTooFewCells =
    "too few cells seen by two or more of the last passes (the passes do not overlap yet, or "
    "what they saw is not a surface)";
constexpr const char* kBaselinePending = "baseline not set yet (the first figures of the run)";

}  // namespace

SurfaceHealthMonitor::SurfaceHealthMonitor(const CalibHealthParams& params)
    : p_(params), k_(std::max(2, params.passes)) {
  const int cells = std::max(1, p_.max_cells);
  slots_ = 1;
  while (slots_ < 2 * static_cast<std::size_t>(cells)) slots_ <<= 1;
  slot_cell_.reset(new std::int32_t[slots_]);
  std::fill(slot_cell_.get(), slot_cell_.get() + slots_, -1);
  cell_key_.reset(new std::int64_t[static_cast<std::size_t>(cells)]);
  acc_.reset(new PassAcc[static_cast<std::size_t>(cells) * static_cast<std::size_t>(k_)]);
  diff_capacity_ = static_cast<std::size_t>(cells) * static_cast<std::size_t>(k_ - 1);
  diffs_.reset(new float[diff_capacity_]);
  thickness_.reset(new float[static_cast<std::size_t>(cells)]);
  pass_seen_.reset(new std::uint8_t[static_cast<std::size_t>(k_)]);
  cos_turn_ = std::cos(p_.turn_deg * 3.14159265358979323846 / 180.0);
  fig_.enabled = true;
  fig_.reason = kNoPass;
  if (p_.baseline_mm > 0) fig_.baseline_mm = p_.baseline_mm;
}

int SurfaceHealthMonitor::cell_for(std::int32_t ix, std::int32_t iy) noexcept {
  const std::int64_t key = cell_key(ix, iy);
  const std::size_t mask = slots_ - 1;
  for (std::size_t i = mix_key(static_cast<std::uint64_t>(key)) & mask;; i = (i + 1) & mask) {
    const std::int32_t c = slot_cell_[i];
    if (c < 0) {
      if (cells_ >= std::max(1, p_.max_cells)) return -1;
      slot_cell_[i] = cells_;
      cell_key_[cells_] = key;
      return cells_++;
    }
    if (cell_key_[c] == key) return c;
  }
}

void SurfaceHealthMonitor::add_point(const PointXYZI& pt) noexcept {
  const double x = pt.x, y = pt.y, z = pt.z;
  const double fx = std::floor(x / p_.cell_m), fy = std::floor(y / p_.cell_m);
  // Not finite, or so far out that the cell number leaves int32: a bad point, never a cell.
  if (!std::isfinite(z) || !(std::fabs(fx) < 2e9) || !(std::fabs(fy) < 2e9)) {
    ++fig_.points_bad;
    return;
  }
  const auto ix = static_cast<std::int32_t>(fx), iy = static_cast<std::int32_t>(fy);
  const int c = cell_for(ix, iy);
  if (c < 0) {
    ++fig_.points_outside;
    return;
  }
  const std::uint64_t id = pass_ + 1;
  PassAcc& a = acc_[static_cast<std::size_t>(c) * static_cast<std::size_t>(k_) +
                    static_cast<std::size_t>(id % static_cast<std::uint64_t>(k_))];
  if (a.pass != id) a = PassAcc{id};
  // Relative to the cell's centre (z: the base frame's), so the moments keep their precision.
  const double v[3] = {x - (ix + 0.5) * p_.cell_m, y - (iy + 0.5) * p_.cell_m, z};
  ++a.n;
  for (int i = 0; i < 3; ++i) a.s[i] += v[i];
  a.ss[0] += v[0] * v[0];
  a.ss[1] += v[0] * v[1];
  a.ss[2] += v[0] * v[2];
  a.ss[3] += v[1] * v[1];
  a.ss[4] += v[1] * v[2];
  a.ss[5] += v[2] * v[2];
  ++fig_.points_used;
  ++pass_points_;
}

void SurfaceHealthMonitor::add_frame(const FrameHeader& h, const PointXYZI* points,
                                     std::uint32_t count) noexcept {
  const double* pos = h.tracked_to_base_position_m;
  if (std::isfinite(pos[0]) && std::isfinite(pos[1]) && std::isfinite(pos[2])) {
    if (!have_anchor_) {
      for (int i = 0; i < 3; ++i) anchor_[i] = pos[i];
      have_anchor_ = true;
      pass_t0_ = h.t_capture_ns;
    } else {
      const double d[3] = {pos[0] - anchor_[0], pos[1] - anchor_[1], pos[2] - anchor_[2]};
      const double len = std::sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
      bool end = false;
      if (len >= p_.step_m) {
        const double u[3] = {d[0] / len, d[1] / len, d[2] / len};
        for (int i = 0; i < 3; ++i) anchor_[i] = pos[i];
        if (!have_dir_) {
          have_dir_ = true;
          for (int i = 0; i < 3; ++i) dir_[i] = u[i];
        } else if (u[0] * dir_[0] + u[1] * dir_[1] + u[2] * dir_[2] < cos_turn_) {
          end = true;  // the next pass starts with this frame, in this direction
          for (int i = 0; i < 3; ++i) dir_[i] = u[i];
        }
      }
      if (!end && p_.max_pass_s > 0 && seconds_from_ns(h.t_capture_ns - pass_t0_) > p_.max_pass_s)
        end = true;
      if (end) {
        end_pass(h.t_capture_ns);
        pass_t0_ = h.t_capture_ns;
      }
    }
  }
  for (std::uint32_t i = 0; i < count; ++i) add_point(points[i]);
}

void SurfaceHealthMonitor::end_pass(TimeNs t_capture_ns) noexcept {
  if (pass_points_ == 0) return;  // an empty pass (nothing seen) is not a pass
  ++fig_.passes;
  evaluate(t_capture_ns);
  ++pass_;
  pass_points_ = 0;
}

void SurfaceHealthMonitor::evaluate(TimeNs t_capture_ns) noexcept {
  const std::uint64_t hi = pass_ + 1;  // ids in (hi - k, hi]
  const std::uint64_t lo = hi > static_cast<std::uint64_t>(k_) ? hi - k_ : 0;
  std::fill(pass_seen_.get(), pass_seen_.get() + k_, std::uint8_t{0});
  std::size_t nd = 0;
  std::uint32_t compared = 0, thick = 0;
  const double min_spread = 0.1 * p_.cell_m;
  for (int c = 0; c < cells_; ++c) {
    PassAcc* row = &acc_[static_cast<std::size_t>(c) * static_cast<std::size_t>(k_)];
    int use[64];
    int m = 0;
    for (int j = 0; j < k_ && m < 64; ++j)
      if (row[j].pass > lo && row[j].pass <= hi &&
          row[j].n >= static_cast<std::uint32_t>(std::max(1, p_.min_points)))
        use[m++] = j;
    // The newest pass (the one that just ended) must be among them: the figure is how well it
    // agrees with the passes before it.
    const int newest = static_cast<int>(hi % static_cast<std::uint64_t>(k_));
    int at = -1;
    for (int a = 0; a < m; ++a)
      if (use[a] == newest) at = a;
    if (m < 2 || at < 0) continue;
    Eigen::Vector3d mean[64];
    Eigen::Matrix3d w = Eigen::Matrix3d::Zero();
    double n_all = 0;
    for (int a = 0; a < m; ++a) {
      const PassAcc& r = row[use[a]];
      const double n = r.n;
      mean[a] = Eigen::Vector3d(r.s[0], r.s[1], r.s[2]) / n;
      Eigen::Matrix3d s2;
      s2 << r.ss[0], r.ss[1], r.ss[2], r.ss[1], r.ss[3], r.ss[4], r.ss[2], r.ss[4], r.ss[5];
      w += s2 - n * mean[a] * mean[a].transpose();  // the pass's scatter about its own mean
      n_all += n;
    }
    w /= n_all;
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es;
    es.computeDirect(w);
    const Eigen::Vector3d ev = es.eigenvalues().cwiseMax(0.0);
    const double t_mm = std::sqrt(ev[0]) * 1e3;
    // Thick (two surfaces, an edge) or seen along a line only (the normal is not defined).
    if (!std::isfinite(t_mm) || t_mm > p_.max_thickness_mm || std::sqrt(ev[1]) < min_spread) {
      ++thick;
      continue;
    }
    const Eigen::Vector3d normal = es.eigenvectors().col(0);
    thickness_[compared++] = static_cast<float>(t_mm);
    for (int a = 0; a < m; ++a) {
      pass_seen_[static_cast<std::size_t>(use[a])] = 1;
      if (a != at && nd < diff_capacity_)
        diffs_[nd++] = static_cast<float>(std::fabs(normal.dot(mean[at] - mean[a])) * 1e3);
    }
  }
  CalibHealthFigure& f = fig_;
  // A pass that shares too few cells with the ones before it (the sideways move between two
  // passes sees each cell along one line only) leaves the figure as it was.
  if (compared < static_cast<std::uint32_t>(std::max(1, p_.min_cells)) || nd == 0) {
    ++f.passes_not_compared;
    if (f.evaluations == 0) f.reason = kTooFewCells;
    return;
  }
  ++f.evaluations;
  f.t_capture_ns = t_capture_ns;
  f.cells_compared = compared;
  f.cells_thick = thick;
  f.passes_compared = 0;
  for (int j = 0; j < k_; ++j) f.passes_compared += pass_seen_[static_cast<std::size_t>(j)];
  const std::size_t drop =
      static_cast<std::size_t>(std::floor(std::clamp(p_.trim, 0.0, 0.9) * static_cast<double>(nd)));
  const std::size_t keep = std::max<std::size_t>(1, nd - drop);
  std::nth_element(diffs_.get(), diffs_.get() + (keep - 1), diffs_.get() + nd);
  double sum = 0;
  for (std::size_t i = 0; i < keep; ++i) sum += static_cast<double>(diffs_[i]) * diffs_[i];
  f.residual_mm = std::sqrt(sum / static_cast<double>(keep));
  std::nth_element(thickness_.get(), thickness_.get() + compared / 2, thickness_.get() + compared);
  f.thickness_mm = thickness_[compared / 2];
  if (p_.baseline_mm <= 0 && f.evaluations <= static_cast<std::uint64_t>(p_.baseline_figures)) {
    // The baseline: the mean of the run's first baseline_figures figures.
    baseline_sum_ += f.residual_mm;
    if (f.evaluations < static_cast<std::uint64_t>(p_.baseline_figures)) {
      f.state = CalibHealthState::kUnknown;
      f.reason = kBaselinePending;
      return;
    }
    f.baseline_mm = std::max(baseline_sum_ / p_.baseline_figures, 1e-6);
  }
  f.ratio = f.residual_mm / std::max(f.baseline_mm, p_.floor_mm);
  f.peak_ratio = std::max(f.peak_ratio, f.ratio);
  f.reason = "";
  // Drift latches: the passes after a knock agree with each other again (the bracket is off by
  // a constant), so the calibration stays suspect for the rest of the run.
  f.drifting = f.ratio > p_.drift_ratio;
  if (f.drifting) {
    f.state = CalibHealthState::kDrift;
    ++f.drift_evaluations;
    if (f.first_drift_capture_ns == 0) f.first_drift_capture_ns = t_capture_ns;
  } else if (f.state != CalibHealthState::kDrift) {
    f.state = CalibHealthState::kOk;
  }
}

}  // namespace echosight
