#pragma once
// SurfaceHealthMonitor: the live calibration health figure (issue #25 item 3, docs/calibration.md
// "Live health"). A well-calibrated rig puts a static surface in the same place whichever pass
// sees it; a bracket that moved (a knocked probe holder), a drifting time offset or a wrong
// scale puts the surface seen by one pass away from that seen by another.
//
// How: the base frame's xy plane is cut into cells (cell_m, open addressing, max_cells); each
// cell keeps plane moments (n, sums, second moments) for each of the last `passes` passes. A
// pass ends where the probe's travel turns by more than turn_deg (a reversal of a serpentine
// scan, the sideways move between passes) or after max_pass_s. At each pass end the figure is
// computed over the cells seen by >= 2 of the last passes (min_points each): the normal from
// the pooled within-pass scatter (so an offset between passes does not tilt it), then per pair
// of passes the distance of their means along it; residual = the RMS of those distances with
// the largest `trim` fraction left out (cells straddling an edge). Cells whose within-pass
// thickness exceeds max_thickness_mm (an object's edge over the bed) are not one surface and are
// left out; the median thickness of the others is reported for reference. Baseline, ratio and
// state: calib_health_params.h.
//
// Contract
// - Every buffer is allocated by the constructor from the params; add_frame(), end_pass() and
//   figure() allocate nothing, take no locks, never throw, log nothing.
// - One thread feeds it (the health thread); figure() is that thread's copy.
// - Points that are not finite are counted (points_bad) and skipped; points of new cells once
//   max_cells are taken are counted (points_outside).
#include <cstdint>
#include <memory>

#include "pipeline/health/calib_health_params.h"
#include "pipeline/messages/calib_health_msg.h"
#include "pipeline/messages/point_batch_msg.h"

namespace echosight {

class SurfaceHealthMonitor {
 public:
  explicit SurfaceHealthMonitor(const CalibHealthParams& params);

  // One frame's points (base frame, metres) with the flange pose it was projected with
  // (header.tracked_to_base_*, header.t_capture_ns): the pass logic first (a turn ends the
  // pass before this frame's points join the next), then the points.
  void add_frame(const FrameHeader& header, const PointXYZI* points, std::uint32_t count) noexcept;
  // Ends the current pass now (the scan ended): computes the figure if it held any point.
  void end_pass(TimeNs t_capture_ns) noexcept;
  const CalibHealthFigure& figure() const noexcept { return fig_; }

 private:
  struct PassAcc {
    std::uint64_t pass = 0;  // pass number + 1 (0: empty)
    std::uint32_t n = 0;
    double s[3] = {0, 0, 0};            // sums, relative to the cell's centre (metres)
    double ss[6] = {0, 0, 0, 0, 0, 0};  // xx xy xz yy yz zz
  };
  void add_point(const PointXYZI& p) noexcept;
  int cell_for(std::int32_t ix, std::int32_t iy) noexcept;  // -1: table full
  void evaluate(TimeNs t_capture_ns) noexcept;

  CalibHealthParams p_;
  int k_;                                      // passes per cell
  std::size_t slots_;                          // hash slots (power of two, >= 2 max_cells)
  std::unique_ptr<std::int32_t[]> slot_cell_;  // cell index or -1
  std::unique_ptr<std::int64_t[]> cell_key_;
  std::unique_ptr<PassAcc[]> acc_;  // max_cells x k_
  int cells_ = 0;
  std::unique_ptr<float[]> diffs_;      // |distance| per compared pair, mm
  std::unique_ptr<float[]> thickness_;  // per compared cell, mm
  std::size_t diff_capacity_;
  std::unique_ptr<std::uint8_t[]> pass_seen_;  // per window pass: held a compared cell
  // Pass logic.
  std::uint64_t pass_ = 0;  // current pass number
  std::uint64_t pass_points_ = 0;
  bool have_anchor_ = false, have_dir_ = false;
  double anchor_[3] = {0, 0, 0}, dir_[3] = {0, 0, 0};
  TimeNs pass_t0_ = 0;
  double cos_turn_;
  double baseline_sum_ = 0;
  CalibHealthFigure fig_;
};

}  // namespace echosight
