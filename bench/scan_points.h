#pragma once
// A point stream shaped like the pipeline's output for a tank scan, for the voxel binning bench:
// level passes along base x, one "frame" every step_m, `beams` first echoes per frame spread
// across a strip in base y, hitting the top surface of a gravel bed (undulation + stone-sized
// bumps) with an object on it (a fuselage-like ellipsoid and a flat wing), plus Gaussian
// position noise. Points arrive in scan order (frame by frame, beam by beam) like the pipeline's
// point batches, so consecutive points are neighbours, as in a real run.
#include <cstdint>
#include <vector>

#include "pipeline/messages/point_batch_msg.h"

namespace echosight::bench {

struct ScanStreamParams {
  double x_start_m = 0.05;  // pass extent along base x
  double x_stop_m = 0.55;
  double step_m = 0.0005;  // probe advance per frame (0.5 mm: 30 mm/s at 60 frames/s)
  int beams = 256;         // echoes per frame
  double strip_m = 0.15;   // width covered by a frame's beams across the pass
  std::vector<double> strip_centres_m = {0.10, 0.15, 0.20, 0.25, 0.30};  // base y of each pass
  int repeats = 2;             // the pass pattern is scanned this many times (new noise each time)
  double noise_xy_m = 0.0002;  // position noise sigma, lateral
  double noise_z_m = 0.0003;   // ... and vertical (mostly along the beam)
  std::uint64_t seed = 7;
};

struct ScanStream {
  std::vector<PointXYZI> points;
  float min[3] = {0, 0, 0};  // bounding box, metres
  float max[3] = {0, 0, 0};
};

ScanStream scan_point_stream(const ScanStreamParams& p);

}  // namespace echosight::bench
