#pragma once
// Temporal calibration: the time offset between the video and the pose stream, found the way
// PLUS's TemporalCalibrationAlgo does it (docs/temporal-calibration.md) from a scan of a flat
// bottom with the probe moving up and down:
//  - video signal: in each frame the bottom's line is found along `scanlines` beams (per beam the
//    brightest sample, then the centre of gravity of the run of samples above `peak_fraction` of
//    that peak around it, as PLUS's COG peak metric), a line is fitted through those points (least
//    squares, points further than 3 robust sigmas dropped, refitted), and the signal is the line's
//    distance from the beams' origin, pixels;
//  - pose signal: the probe position projected onto its principal axis of motion (PCA of the
//    positions, PLUS's vtkPlusPrincipalMotionDetectionAlgo), metres;
//  - both normalised (zero mean, unit standard deviation over the frames that overlap), the lag L
//    minimising the mean squared difference video(t) vs pose(t + L) (pose linearly interpolated)
//    is searched coarse (`coarse_step_s` over +-max_lag_s) then fine (`fine_step_s` around the
//    coarse best), refined by a parabola through the three best fine samples. The pose axis's
//    sign is free: both are tried.
// L is what `sync.time_offset_s` must be: frame stamp + L = pose-clock time of the frame's
// content (a capture latency d gives L = -d).
//
// Contract: tool code; allocates; detect_bottom_line never throws; estimate_time_offset throws
// std::invalid_argument naming what is missing (too few frames / poses, no motion).
#include <Eigen/Core>
#include <cstdint>
#include <string>
#include <vector>

#include "pipeline/geometry/fan_geometry.h"

namespace echosight {

struct LineDetectOptions {
  int scanlines = 40;           // beams sampled across the middle of the fan (PLUS: 40)
  double beam_span = 0.6;       // share of the fan's beams used (the middle), 0..1
  double peak_fraction = 0.5;   // COG over the run above this share of the beam's peak (PLUS 0.5)
  double skip_near_px = 10;     // samples this close to radius_start are ignored (ring-down)
  int min_valid_scanlines = 5;  // fewer line points: no line in this frame (PLUS: 5)
  std::uint8_t min_peak = 40;   // a beam whose peak is below this grey level gives no point
};

// Distance (pixels) of the bottom line from the fan origin (convex: the apex; linear: the
// transducer row's middle); false when fewer than min_valid_scanlines beams found it.
bool detect_bottom_line(const std::uint8_t* image, int width, int height, const FanGeometry& fan,
                        const LineDetectOptions& options, double* distance_px);

struct TemporalSignals {
  std::vector<double> video_t_s, video;        // per frame with a line: stamp, line distance (px)
  std::vector<double> pose_t_s;                // per pose: stamp
  std::vector<Eigen::Vector3d> pose_position;  // per pose: probe position (any length unit)
};

struct TemporalCalibOptions {
  double max_lag_s = 0.5;
  double coarse_step_s = 0.002;
  double fine_step_s = 0.0001;
  double min_correlation = 0.95;  // below: the signals do not follow each other (reliable=false)
};

struct TemporalCalibResult {
  double offset_s = 0;     // the value for sync.time_offset_s
  double ssd = 0;          // normalised mean squared difference at the offset (0 = perfect)
  double correlation = 0;  // of the normalised signals at the offset
  std::size_t frames_used = 0, poses_used = 0;
  double video_swing_px = 0;        // peak to peak of the video signal
  double pose_swing = 0;            // ... of the pose signal (the positions' unit)
  std::vector<double> pose_signal;  // per pose: projection on the principal axis (signed)
  // Whether to trust it: correlation >= min_correlation, the offset not at the edge of the
  // search, and the frames far enough apart in time; `why` says what failed.
  bool reliable = false;
  std::string why;
};

TemporalCalibResult estimate_time_offset(const TemporalSignals& signals,
                                         const TemporalCalibOptions& options = {});

}  // namespace echosight
