#pragma once
// PoseSample: one pose of the tracked frame (the robot flange, or a PLUS tool) in the base frame.
// Producer: a pose source (pose reader stage). Consumer: the synchronizer.
// Poses are never dropped on overload: the pose source waits for ring space instead.
#include <cstdint>

#include "pipeline/runtime/clock.h"

namespace echosight {

struct PoseSample {
  TimeNs t_sample_ns = 0;                     // when the pose was true, host CLOCK_MONOTONIC
  TimeNs t_published_ns = 0;                  // when the pose source pushed it
  std::uint64_t seq = 0;                      // source's running number
  double position_m[3] = {0, 0, 0};           // TrackedToBase translation, metres
  double orientation_xyzw[4] = {0, 0, 0, 1};  // TrackedToBase rotation, unit quaternion
};

}  // namespace echosight
