#pragma once
// FrameTrace: when each stage handed one frame on (CLOCK_MONOTONIC ns), so the time from capture
// to the glasses can be split by stage (docs/dds.md rt/echosight/frame_trace, docs/hil-soak.md).
// Each stage stamps its own field just before it publishes the frame's message and copies the
// earlier ones forward; a stamp includes the wait in the stage's input ring.
#include "pipeline/runtime/clock.h"

namespace echosight {

struct FrameTrace {
  TimeNs grabbed_ns = 0;    // grabber pushed the frame
  TimeNs synced_ns = 0;     // synchronizer pushed it with its pose
  TimeNs echoed_ns = 0;     // echo filter pushed its echoes
  TimeNs projected_ns = 0;  // back-projector pushed its points
  TimeNs hashed_ns = 0;     // voxel hash stage inserted them and copied them to the taps
};

}  // namespace echosight
