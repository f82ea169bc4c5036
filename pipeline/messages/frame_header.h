#pragma once
// FrameHeader: what every per-frame message after the synchronizer says about its frame, one
// struct the stages copy forward whole instead of field by field: which frame, when it was
// captured and ready, the stage hand-over stamps so far, the tracked pose it was projected
// with, and how many entries the message's payload holds.
#include <cstdint>

#include "pipeline/messages/frame_trace.h"
#include "pipeline/runtime/clock.h"

namespace echosight {

struct FrameHeader {
  std::uint64_t frame_seq = 0;  // the grabber's running frame number
  TimeNs t_capture_ns = 0;      // capture time on the run's time base
  TimeNs t_ready_ns = 0;        // when the frame and both bracketing poses were available
  FrameTrace trace;             // stage hand-over stamps so far
  // The tracked (flange) pose at capture, TrackedToBase: the probe pose for the glasses.
  double tracked_to_base_position_m[3] = {0, 0, 0};
  double tracked_to_base_xyzw[4] = {0, 0, 0, 1};
  std::uint32_t count = 0;  // entries in the payload (echoes, points)
};

}  // namespace echosight
