#pragma once
// CalibHealthFigure: the live calibration health figure (pipeline/health/surface_health.h,
// docs/calibration.md "Live health"): how far apart the surfaces seen by the last passes lie.
// Producer: the health thread (CalibHealthStage), at every pass end. Consumers: the status
// message (PipelineStatusMsg::calib_health: DDS, the recording), summary.json.
// Plain data, fixed size; `reason` points at a string literal.
#include <cstdint>

#include "pipeline/runtime/clock.h"

namespace echosight {

enum class CalibHealthState : std::uint8_t { kUnknown = 0, kOk = 1, kDrift = 2 };

inline const char* calib_health_state_name(CalibHealthState s) noexcept {
  switch (s) {
    case CalibHealthState::kOk:
      return "ok";
    case CalibHealthState::kDrift:
      return "drift";
    default:
      return "unknown";
  }
}

struct CalibHealthFigure {
  bool enabled = false;  // false: the monitor is off (calib_health.enabled)
  // kDrift latches for the run once a figure was above the drift ratio (`drifting`: the last
  // figure is); kOk once a baseline is set and no figure was.
  CalibHealthState state = CalibHealthState::kUnknown;
  bool drifting = false;
  const char* reason = "no pass has ended yet";  // why unknown ("" otherwise)
  double residual_mm = 0;    // trimmed RMS of inter-pass distances along the surface normal
  double baseline_mm = 0;    // 0 until set
  double ratio = 0;          // residual / max(baseline, floor); 0 until a baseline
  double thickness_mm = 0;   // median intra-pass thickness of the compared cells (reference)
  std::uint64_t passes = 0;  // passes ended so far
  std::uint32_t passes_compared = 0;      // of the last `passes`, those holding compared cells
  std::uint32_t cells_compared = 0;       // cells seen by >= 2 of them, one surface
  std::uint32_t cells_thick = 0;          // cells seen by >= 2 but left out: not one surface
  std::uint64_t evaluations = 0;          // figures computed (at pass ends)
  std::uint64_t passes_not_compared = 0;  // pass ends that shared too few cells: no figure
  std::uint64_t drift_evaluations = 0;    // of them, in state drift
  double peak_ratio = 0;                  // the largest ratio so far
  TimeNs first_drift_capture_ns = 0;      // capture time of the frame that ended the first
                                          // drifting pass (0: none)
  TimeNs t_capture_ns = 0;                // capture time of the frame that ended the last
                                          // compared pass
  std::uint64_t points_used = 0, points_bad = 0, points_outside = 0;  // bad: not finite;
                                                                      // outside: grid full
  std::uint64_t batches_missed = 0;  // per-frame batches the health thread's tap lost
};

}  // namespace echosight
