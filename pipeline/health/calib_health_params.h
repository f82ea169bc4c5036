#pragma once
// CalibHealthParams: the `[calib_health]` table (docs/config.md): the live calibration health
// figure (surface_health.h, docs/calibration.md "Live health"). Sizes fix every buffer at
// start-up; SI units.
namespace echosight {

struct CalibHealthParams {
  bool enabled = true;
  // The grid: cells of the base frame's xy plane, this wide; at most max_cells of them (the
  // points of cells past it are counted, not used). 0.010 m x 8192 cells covers 0.82 m^2.
  double cell_m = 0.010;
  int max_cells = 8192;
  // Passes: a pass ends where the probe's travel (over steps of step_m) turns by more than
  // turn_deg from the pass's direction (a reversal, a sideways move between passes), or after
  // max_pass_s of one pass (a probe held still or wandering).
  double step_m = 0.005;
  double turn_deg = 60.0;
  double max_pass_s = 20.0;
  // The figure, at every pass end: how far the pass that ended lies from the `passes` - 1 before
  // it, over the cells it shares with at least one of them (min_points points or more each).
  int passes = 8;
  int min_points = 30;
  int min_cells = 20;           // fewer cells compared: state unknown
  double max_thickness_mm = 3;  // a cell thicker than this within a pass is not one surface
  double trim = 0.1;            // the largest fraction of the differences left out (edges)
  // Baseline: baseline_mm if > 0 (e.g. echosight-calibrate --check's residual), else the mean
  // of the run's first baseline_figures figures. State drift: a residual above
  // drift_ratio x max(baseline, floor_mm).
  double baseline_mm = 0;
  int baseline_figures = 2;
  double floor_mm = 0.5;
  double drift_ratio = 2.0;
  int tap_depth = 64;  // per-frame point batches waiting for the health thread
};

}  // namespace echosight
