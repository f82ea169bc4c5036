#pragma once
// The simulated scans of the daemon-level tests, sized for the build they run in. The
// sanitizer builds render and run the kernels 7-10x slower than the plain build (echosightd
// --fast on the quick preset, 2026-12-24: 3.7 s plain, 26 s under ASan/UBSan), and what these
// tests check there (the files, counters, topics and signals of a run, memory and UB errors on
// the way) holds on a shorter sweep: under the sanitizers they scan half the quick preset's
// pass length. The plain build runs the quick preset as it ships.
#include <string>

#include "pipeline/sim/sim_config.h"

namespace echosight::test {

inline constexpr double kSanitizerPassLengthScale = 0.3;  // the quick preset: 0.6

inline SimConfig quick_scan() {
  SimConfig c = quick_sim_config();
  if (ECHOSIGHT_SANITIZER_RUN) c.trajectory.pass_length_scale = kSanitizerPassLengthScale;
  return c;
}

// quick_scan() as echosightd config text: [sim] with preset "quick" and `sim_keys` (lines of
// the [sim] table), then under the sanitizers the shorter passes ([sim.trajectory]).
inline std::string quick_scan_toml(const std::string& sim_keys = "") {
  std::string t = "[sim]\npreset = \"quick\"\n" + sim_keys;
  if (ECHOSIGHT_SANITIZER_RUN)
    t +=
        "[sim.trajectory]\npass_length_scale = " + std::to_string(kSanitizerPassLengthScale) + "\n";
  return t;
}

}  // namespace echosight::test
