#pragma once
// EchoFilterParams: the echo filter's settings ([echo], docs/config.md). Params only: config/
// fills it from TOML without seeing the filter.
#include <string>

namespace echosight {

struct EchoFilterParams {
  int beams = 256;              // polar grid: beams across the fan (<= kMaxBeams)
  int samples = 480;            // range samples per beam, radius_start..radius_stop
  int smooth_window = 3;        // box smoothing along range, samples (1 = off)
  double tgc_db_per_cm = 0.0;   // extra time-gain compensation, dB per cm of range
  double mm_per_px = 0.22;      // range scale for TGC and blanking, mm per pixel along a beam
  double threshold_abs = 60.0;  // grey level an echo must exceed, whatever the noise
  double noise_k = 4.0;         // ... and median + noise_k * robust sigma of the frame
  int min_run = 3;              // samples the signal must stay above threshold
  double blank_near_mm = 2.0;   // near-field blanking from radius_start (ring-down)
  int noise_stride_beams = 16;  // sparse grid for the per-frame noise estimate
  int noise_stride_samples = 4;
  // The shadow cue (issue #22): a true surface shadows what lies behind it on its beam; a
  // particle, a bubble's edge or a fish barely does. When the next echo behind a beam's first
  // is brighter than it by at least this many grey levels (smoothed peaks, after TGC; the
  // image is log-compressed, so this is a level difference in dB terms), the first is taken
  // for something floating and the beam keeps the one behind. 0 = off (the paper's rule).
  double look_past_grey = 0.0;
  int look_past_max = 2;  // echoes a beam may look past (several particles on one beam)

  std::string validate() const;  // empty when usable, else names the bad field
};

}  // namespace echosight
