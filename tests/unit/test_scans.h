#pragma once
// The simulated scans of the daemon-level tests, sized for the build they run in. The
// sanitizer builds render and run the kernels 7-10x slower than the plain build (echosightd
// --fast on the quick preset, 2026-12-24: 3.7 s plain, 26 s under ASan/UBSan), and what these
// tests check there (the files, counters, topics and signals of a run, memory and UB errors on
// the way) holds on a shorter sweep: under the sanitizers they scan a third of the quick
// preset's pass length (half where the worker must find the airplane), drawn with one ray
// across the slice instead of three (kSanitizerElevationRays: the renderer was 58 % of an
// ASan daemon run, and one ray took a quick scan from 13.0 to 9.9 s, 2026-12-24; speckle and
// noise stay, so the echo filter sees the images it always sees; the Sim* tests hold the
// full image model under the sanitizers). The plain build runs the quick preset as it ships.
#include <string>

#include "pipeline/sim/sim_config.h"

namespace echosight::test {

// A third of the quick preset's pass length (0.6). ObjectOutputs keeps half
// (kSanitizerPassLengthScaleForTheObject): on a third the worker finds no airplane to label.
inline constexpr double kSanitizerPassLengthScale = 0.2;
inline constexpr double kSanitizerPassLengthScaleForTheObject = 0.3;
inline constexpr int kSanitizerElevationRays = 1;

inline SimConfig quick_scan() {
  SimConfig c = quick_sim_config();
  if (ECHOSIGHT_SANITIZER_RUN) {
    c.trajectory.pass_length_scale = kSanitizerPassLengthScale;
    c.render.elevation_rays = kSanitizerElevationRays;
  }
  return c;
}

// Under the sanitizers: the [sim.render] lines of the cheaper image model (above).
inline std::string sanitizer_render_toml() {
  if (!ECHOSIGHT_SANITIZER_RUN) return "";
  return "[sim.render]\nelevation_rays = " + std::to_string(kSanitizerElevationRays) + "\n";
}

// quick_scan() as echosightd config text: [sim] with preset "quick" and `sim_keys` (lines of
// the [sim] table), then under the sanitizers the one-ray slice ([sim.render]) and the shorter
// passes ([sim.trajectory]).
inline std::string quick_scan_toml(const std::string& sim_keys = "",
                                   double sanitizer_scale = kSanitizerPassLengthScale) {
  std::string t = "[sim]\npreset = \"quick\"\n" + sim_keys + sanitizer_render_toml();
  if (ECHOSIGHT_SANITIZER_RUN)
    t += "[sim.trajectory]\npass_length_scale = " + std::to_string(sanitizer_scale) + "\n";
  return t;
}

}  // namespace echosight::test
