#pragma once
// Calibration without a phantom (issue #25, docs/calibration.md): the video-to-pose time
// offset (sync.time_offset_s), the hand-eye transform (calibration.probe_to_flange, 6 DoF) and
// optionally the image scale (mm_per_px) from a sweep over a static surface, by making the
// surface seen from the different passes coincide.
//
// Model. Frame f (capture stamp t_f) has echoes at pixels u; with the parameters
//   p = FlangeToBase(t_f + time_offset) * ProbeToFlange0 * Exp(d) * (s * ImageToProbe * u)
// where Exp(d) is the rigid correction (rotation vector r, translation t, both in the probe
// frame: the bracket's error as the probe sees it) and s = exp(log_scale) the image scale.
// The surface is a plane (a flat bottom), or with cell_m > 0 one plane per cell of the base
// xy grid (any static scene: each cell's patch must coincide from every pass); each plane is
// refitted (total least squares) at every evaluation (variable projection), so the residual
// of an echo is its distance to the plane of its cell, and the cost is the surface's
// thickness. Levenberg-Marquardt with central-difference Jacobians; outliers beyond 3 robust
// sigmas (1.4826 MAD, at least 0.3 mm) are dropped between rounds; the offset is first
// searched coarsely (2 ms steps) so a large one cannot trap the fit.
//
// Uncertainty. The covariance is the largest of the white-noise one (s^2 (J^T J)^-1) and the
// sandwich estimates clustered by frame ((J^T J)^-1 (sum_f g_f g_f^T) (J^T J)^-1, g_f = J_f^T
// r_f: the echoes of one frame share its pose error and speckle) and, with 20 planes or more,
// by plane (a cell's misfit is shared by every pass over it). Directions of J^T J (columns
// normalised) with eigenvalues below 1e-9 of the largest are unconstrained: every parameter
// with a weight above 0.2 in one gets an infinite sigma. A parameter whose sigma exceeds its
// tolerance (or that ran into its bound) is reported as not constrained by the recorded
// motion, with the motion that would constrain it, held at its prior, and the others refitted
// from the prior without it (one at a time, the worst first). The offset also needs the
// echoes to move along the surface normal (min_time_excitation_mps): its Jacobian alone would
// take the poses' noise, interpolated, for motion.
//
// Contract: tool code; allocates; never throws on bad input (the result says what is missing).
#include <Eigen/Geometry>
#include <array>
#include <functional>
#include <string>
#include <vector>

#include "pipeline/calib/sweep_record.h"

namespace echosight {

// The parameters, in this order everywhere.
enum CalibParam : int { kTimeOffset = 0, kTx, kTy, kTz, kRx, kRy, kRz, kLogScale, kCalibParams };
const char* calib_param_name(int k);    // "time_offset", "tx", ..., "scale"
const char* calib_param_motion(int k);  // the motion that constrains it, in words

struct CalibPrior {  // the rig's current calibration (the config), where the fit starts
  double time_offset_s = 0;
  Eigen::Isometry3d probe_to_flange = Eigen::Isometry3d::Identity();
  Eigen::Affine3d image_to_probe = Eigen::Affine3d::Identity();
};

struct SurfaceCalibOptions {
  std::array<bool, kCalibParams> estimate{true, true, true, true, true, true, true, false};
  double cell_m = 0;           // 0: one plane (a flat bottom); > 0: a plane per xy cell
  double time_search_s = 0.2;  // coarse search of the offset over prior +- this (0: none)
  int max_iterations = 50;     // Levenberg-Marquardt, per round
  int min_frames = 30;         // frames with at least min_echoes_per_frame echoes
  int min_echoes_per_frame = 8;
  double min_position_spread_m = 2e-3;  // less, and less rotation: the poses never move
  double min_rotation_spread_rad = 0.0175;
  // The fit moves the bracket at most this far from the prior (a parameter that ends at its
  // bound is not constrained); the offset stays within time_search_s + 50 ms of the prior.
  double max_correction_m = 0.03;
  double max_correction_rad = 10 * 3.14159265358979323846 / 180;  // 10 degrees
  double max_log_scale = 0.1;                                     // +- 10 %
  // Thicker after the fit: the model (one plane, or a plane per cell) does not fit the scene,
  // and its misfit would bias the estimate while the sigmas, which see only noise, stay small.
  // Simulated flat bottom: 0.14 mm, 96 %; a gravel bed in 10 mm cells 0.36 mm (its estimate
  // 0.36 mm off), the airplane scene in 10 mm cells 0.46 mm and 83 % (2 mm off): refused.
  double max_surface_rms_m = 0.3e-3;
  double min_inlier_share = 0.9;  // fewer echoes on the surface: no static surface
  // Tolerances: a parameter with a larger sigma is not constrained by the sweep.
  double max_sigma_time_s = 1e-3;
  double max_sigma_m = 0.3e-3;
  double max_sigma_rad = 0.2 * 3.14159265358979323846 / 180;  // 0.2 degrees
  double max_sigma_log_scale = 3e-3;
  // The time offset shows only where the echoes move along the surface's normal (up and down,
  // tilting): slower than this (rms): not constrained, whatever its sigma.
  double min_time_excitation_mps = 2e-3;
  std::function<void(const std::string&)> progress;  // a line per stage of the fit
};

struct SurfaceCalibResult {
  bool reliable = false;
  std::string why;  // what is missing, when not reliable

  // Per parameter: estimated (asked for), constrained (by the sweep), value (the estimate;
  // the prior where not estimated or not constrained) and sigma (one standard deviation;
  // +inf where unconstrained). Units: s, m, rad, log of the scale factor.
  std::array<bool, kCalibParams> estimated{}, constrained{};
  std::array<double, kCalibParams> value{}, sigma{};
  double time_offset_s = 0;
  Eigen::Isometry3d probe_to_flange = Eigen::Isometry3d::Identity();
  double scale = 1;  // image scale factor (mm_per_px multiplies by it)

  // Surface thickness: RMS distance of the inlier echoes to their plane (m), with the prior
  // calibration (the --check figure) and with the estimate; and how many took part.
  double rms_prior_m = 0, rms_m = 0;
  double inlier_share = 0;
  std::size_t frames_used = 0, points_used = 0, planes = 0;
  double position_spread_m = 0, rotation_spread_rad = 0;
  // Unconstrained directions of J^T J as combinations of named parameters ("0.71 tx - 0.70 rz").
  std::vector<std::string> weak_directions;
  // Per parameter that the sweep cannot constrain: "tx: tilt the probe ...".
  std::vector<std::string> advice;
};

SurfaceCalibResult calibrate_from_surface(const SweepRecord& record, const CalibPrior& prior,
                                          const SurfaceCalibOptions& options = {});

// The bracket with the correction applied: ProbeToFlange0 * Exp(r, t).
Eigen::Isometry3d corrected_probe_to_flange(const Eigen::Isometry3d& prior,
                                            const Eigen::Vector3d& rotation_vector,
                                            const Eigen::Vector3d& translation);

}  // namespace echosight
