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
  float confidence = 0;       // its voxel's occupancy probability once in the map (0 before)
};

// One beam of the frame as a measurement of empty water (the evidence map's carving): from
// where the echo search starts (after near-field blanking) to its echo, or to the end of the
// searched range when it found none. Base frame, metres.
struct BeamRay {
  float start[3] = {0, 0, 0};
  float end[3] = {0, 0, 0};
  std::uint32_t hit = 0;  // 1: end is the beam's echo; 0: no echo up to end
};

struct PointBatchMsg {
  FrameHeader header;  // the echo batch's, copied whole; header.count points follow
  PointXYZI points[kMaxBeams];
  std::uint32_t ray_count = 0;  // every beam of the frame when carving is on, else 0
  BeamRay rays[kMaxBeams];
};

}  // namespace echosight
