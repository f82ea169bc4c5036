#pragma once
// EchoBatchMsg: the first strong echo of every beam of one frame (beams without one are absent).
// Producer: echo filter. Consumer: back-projector.
#include <cstdint>

#include "pipeline/messages/frame_header.h"

namespace echosight {

constexpr int kMaxBeams = 1024;  // upper bound of echo.beams; fixes message sizes at compile time

struct Echo {
  std::uint16_t beam = 0;  // beam index, 0 .. echo.beams-1
  float range_px = 0;      // along the beam from its start (FanGeometry::beam), pixels
  float angle_rad = 0;     // beam angle (0 for linear probes)
  float intensity = 0;     // peak grey level after smoothing and TGC, 0..255 scale
};

struct EchoBatchMsg {
  FrameHeader header;  // header.count echoes follow
  Echo echoes[kMaxBeams];
};

}  // namespace echosight
