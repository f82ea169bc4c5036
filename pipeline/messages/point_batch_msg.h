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
  FrameHeader header;  // the echo batch's, copied whole; header.count points follow
  PointXYZI points[kMaxBeams];
};

}  // namespace echosight
