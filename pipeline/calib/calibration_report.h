#pragma once
// What echosight-calibrate prints and writes (docs/calibration.md): the estimates with their
// uncertainty against the configured values, what the sweep cannot constrain and the motion
// that would, the surface thickness before / after, the --check verdict, and the TOML snippet
// for the rig config ([sync] time_offset_s, [calibration] probe_to_flange and mm_per_px).
//
// Contract: tool code; allocates; pure functions of their arguments.
#include <string>

#include "pipeline/calib/surface_calibration.h"

namespace echosight {

struct ReportContext {
  bool derived_image_to_probe = true;  // ImageToProbe from the fan and mm_per_px (else given)
  double mm_per_px[2] = {0.22, 0.22};  // the configured spacing
};

// The estimate table (one line per parameter) and the notes that follow it.
std::string calibration_report(const SurfaceCalibResult& r, const CalibPrior& prior,
                               const ReportContext& ctx);

// --check: whether the configured calibration is consistent with the sweep, or recalibration
// would pay (a parameter off by more than 3 sigma and the surface at least 10 % and 0.02 mm
// thinner with the estimate).
bool recalibration_pays(const SurfaceCalibResult& r, const CalibPrior& prior);
std::string check_report(const SurfaceCalibResult& r, const CalibPrior& prior);

// The TOML snippet: only the constrained, estimated parameters.
std::string calibration_snippet(const SurfaceCalibResult& r, const ReportContext& ctx);

}  // namespace echosight
