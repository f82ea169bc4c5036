#pragma once
// PointBatchMsg: one frame's echoes as points in the base frame, metres.
// Producer: back-projector. Consumer: voxel hash stage (which copies it on to the DDS publisher's
// tap ring, if one is attached).
#include <cstdint>

#include "pipeline/messages/echo_batch_msg.h"

namespace echosight {

struct PointXYZI {
  float x = 0, y = 0, z = 0;  // base frame, metres
  float intensity = 0;        // grey level, 0..255 scale
};

struct PointBatchMsg {
  std::uint64_t frame_seq = 0;
  TimeNs t_capture_ns = 0;
  TimeNs t_ready_ns = 0;
  FrameTrace trace;  // stage hand-over stamps so far
  // The tracked (flange) pose the points were projected with: the probe pose for the glasses.
  double tracked_to_base_position_m[3] = {0, 0, 0};
  double tracked_to_base_xyzw[4] = {0, 0, 0, 1};
  std::uint32_t count = 0;
  PointXYZI points[kMaxBeams];
};

}  // namespace echosight
