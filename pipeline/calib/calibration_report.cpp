#include "pipeline/calib/calibration_report.h"

#include <cmath>
#include <cstdarg>
#include <cstdio>
#include <sstream>

#include "pipeline/geometry/angles.h"

namespace echosight {

namespace {

__attribute__((format(printf, 1, 2))) std::string sf(const char* f, ...) {
  char buf[256];
  va_list ap;
  va_start(ap, f);
  std::vsnprintf(buf, sizeof buf, f, ap);
  va_end(ap);
  return buf;
}

// Display scale and unit per parameter: ms, mm, degrees, percent.
double display(int k) {
  if (k == kTimeOffset) return 1e3;
  if (k >= kTx && k <= kTz) return 1e3;
  if (k >= kRx && k <= kRz) return 1.0 / kDeg;
  return 100.0;
}
const char* unit(int k) {
  if (k == kTimeOffset) return "ms";
  if (k >= kTx && k <= kTz) return "mm";
  if (k >= kRx && k <= kRz) return "deg";
  return "%";
}
const char* meaning(int k) {
  static const char* const kMeaning[kCalibParams] = {"sync.time_offset_s",
                                                     "bracket shift along probe x (lateral)",
                                                     "bracket shift along probe y (elevation)",
                                                     "bracket shift along probe z (beam axis)",
                                                     "bracket rotation about probe x",
                                                     "bracket rotation about probe y",
                                                     "bracket rotation about probe z",
                                                     "image scale (mm_per_px) change"};
  return kMeaning[k];
}

}  // namespace

std::string calibration_report(const SurfaceCalibResult& r, const CalibPrior& prior,
                               const ReportContext& ctx) {
  std::ostringstream o;
  o << "sweep: " << r.frames_used << " frames, " << r.points_used << " echoes, " << r.planes
    << (r.planes == 1 ? " plane" : " planes") << "; probe moved "
    << sf("%.1f mm and %.1f deg", 1e3 * r.position_spread_m, r.rotation_spread_rad / kDeg) << "\n";
  o << "surface thickness (rms of the echoes about their surface): configured "
    << sf("%.3f mm, calibrated %.3f mm (%.0f %% of the echoes on the surface)", 1e3 * r.rms_prior_m,
          1e3 * r.rms_m, 100 * r.inlier_share)
    << "\n";
  if (r.frames_used == 0) return o.str();
  o << "estimates (change from the configured value +- one standard deviation):\n";
  for (int k = 0; k < kCalibParams; ++k) {
    if (!r.estimated[static_cast<std::size_t>(k)]) continue;
    const double s = display(k);
    const double base = k == kTimeOffset ? prior.time_offset_s : 0.0;
    std::string b;
    if (r.constrained[static_cast<std::size_t>(k)]) {
      if (k == kLogScale)
        b = sf("  %-11s %+9.3f +- %.3f %-3s  (%s)\n", calib_param_name(k),
               s * (std::exp(r.value[k]) - 1), s * r.sigma[k], unit(k), meaning(k));
      else
        b = sf("  %-11s %+9.3f +- %.3f %-3s  (%s)\n", calib_param_name(k), s * (r.value[k] - base),
               s * r.sigma[k], unit(k), meaning(k));
    } else {
      b = sf("  %-11s   NOT CONSTRAINED by this sweep (kept as configured; %s)\n",
             calib_param_name(k), meaning(k));
    }
    o << b;
  }
  std::string held;
  for (int k = 0; k < kCalibParams; ++k)
    if (r.estimated[static_cast<std::size_t>(k)] && !r.constrained[static_cast<std::size_t>(k)])
      held += std::string(held.empty() ? "" : ", ") + calib_param_name(k);
  if (!held.empty())
    o << "NOTE: the estimates above hold " << held
      << " at the configured values; if those are wrong, so are the estimates: do not use "
         "them before a sweep constrains every parameter\n";
  if (r.estimated[kTimeOffset] && r.constrained[kTimeOffset])
    o << sf("sync.time_offset_s = %.5f (+- %.5f)", r.time_offset_s, r.sigma[kTimeOffset]) << "\n";
  const Eigen::Matrix4d m = r.probe_to_flange.matrix();
  o << "probe_to_flange (ProbeToFlange, metres):\n";
  for (int i = 0; i < 4; ++i)
    o << sf("  %10.6f %10.6f %10.6f %10.6f", m(i, 0), m(i, 1), m(i, 2), m(i, 3)) << "\n";
  if (r.estimated[kLogScale] && r.constrained[kLogScale]) {
    if (ctx.derived_image_to_probe)
      o << sf("mm_per_px = [%.5f, %.5f]", ctx.mm_per_px[0] * r.scale, ctx.mm_per_px[1] * r.scale)
        << "\n";
    else
      o << sf("image scale factor %.5f (ImageToProbe is given: scale its first three rows by it)",
              r.scale)
        << "\n";
  }
  for (const std::string& w : r.weak_directions) o << "unconstrained direction: " << w << "\n";
  for (const std::string& a : r.advice) o << "to constrain " << a << "\n";
  return o.str();
}

bool recalibration_pays(const SurfaceCalibResult& r, const CalibPrior& prior) {
  bool off = false;
  for (int k = 0; k < kCalibParams; ++k) {
    if (!r.constrained[static_cast<std::size_t>(k)]) continue;
    const double base = k == kTimeOffset ? prior.time_offset_s : 0.0;
    if (std::fabs(r.value[k] - base) > 3 * r.sigma[k]) off = true;
  }
  return off && r.rms_prior_m > 1.1 * r.rms_m && r.rms_prior_m - r.rms_m > 0.02e-3;
}

std::string check_report(const SurfaceCalibResult& r, const CalibPrior& prior) {
  std::ostringstream o;
  o << sf("check: surface thickness %.3f mm with the configured calibration, %.3f mm with the "
          "estimate",
          1e3 * r.rms_prior_m, 1e3 * r.rms_m)
    << "\n";
  if (recalibration_pays(r, prior))
    o << "check: RECALIBRATE: the configured calibration is off by more than 3 sigma and the "
         "estimate makes the surface "
      << sf("%.0f %% thinner", 100 * (1 - r.rms_m / r.rms_prior_m))
      << " (write it with --write FILE)\n";
  else
    o << "check: the configured calibration is consistent with this sweep (recalibration would "
         "not pay)\n";
  return o.str();
}

std::string calibration_snippet(const SurfaceCalibResult& r, const ReportContext& ctx) {
  std::ostringstream o;
  o.precision(9);
  o << "# echosight-calibrate: surface thickness " << 1e3 * r.rms_prior_m << " mm -> "
    << 1e3 * r.rms_m << " mm over " << r.frames_used << " frames\n";
  if (r.constrained[kTimeOffset]) o << "[sync]\ntime_offset_s = " << r.time_offset_s << "\n";
  bool pf = false;
  for (int k = kTx; k <= kRz; ++k) pf = pf || r.constrained[static_cast<std::size_t>(k)];
  const bool scale = r.constrained[kLogScale] && ctx.derived_image_to_probe;
  if (pf || scale) o << "[calibration]\n";
  if (pf) {
    const Eigen::Matrix4d m = r.probe_to_flange.matrix();
    o << "probe_to_flange = [";
    for (int i = 0; i < 4; ++i)
      for (int j = 0; j < 4; ++j) o << m(i, j) << (i == 3 && j == 3 ? "]\n" : ", ");
  }
  if (scale)
    o << "mm_per_px = [" << ctx.mm_per_px[0] * r.scale << ", " << ctx.mm_per_px[1] * r.scale
      << "]\n";
  return o.str();
}

}  // namespace echosight
