#pragma once
// Input frames for the echo filter / back-projection bench: grey fan images of the configured
// size (820 x 616 for the simulated scanner) with the flange pose of each.
//  - simulator_frames(): rendered by the built-in simulator through the same source the daemon
//    uses (make_sources), from a short scan sampled at a low frame rate so the frames spread
//    over the whole scan (level and tilted passes, bed and object).
//  - synthetic_frames(): drawn here, without the simulator: speckle background inside the fan,
//    a bright first echo per beam (a bed with bumps, an object closer to the probe in the middle
//    beams), a decaying gravel tail, an acoustic shadow and a reverberation at twice the depth
//    from the probe face; white overlay blocks outside the fan.
#include <Eigen/Geometry>
#include <cstdint>
#include <string>
#include <vector>

#include "pipeline/config/config.h"
#include "pipeline/geometry/fan_geometry.h"

namespace echosight::bench {

// The config's rig scanning quick_sim_config()'s scan with the config's seed, from the
// simulated sources: the input of the benches that take a real simulated scan.
Config quick_simulated_scan(const Config& config);

struct FrameSet {
  int width = 0;
  int height = 0;
  std::vector<std::vector<std::uint8_t>> frames;  // width * height grey bytes each
  std::vector<Eigen::Isometry3d> poses;           // FlangeToBase of each frame
  std::string origin;                             // where the frames came from, for the report
};

// About n frames from the simulator (the config's rig, quick_sim_config's scan, sampled evenly
// over the whole scan). Returns an empty set and sets *why when the simulator fails.
FrameSet simulator_frames(const Config& config, int n, std::string* why);

FrameSet synthetic_frames(const FanGeometry& fan, int n, std::uint64_t seed);

}  // namespace echosight::bench
