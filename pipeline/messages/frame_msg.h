#pragma once
// FrameMsg: a grabbed 8-bit grey frame, by reference to a slot of the FramePool.
// Producer: grabber stage. Consumer: synchronizer, which forwards it (with its pose or a drop
// reason) to the echo filter; the echo filter returns the slot to the pool's free ring.
#include <cstdint>

#include "pipeline/runtime/clock.h"

namespace echosight {

struct FrameMsg {
  std::uint64_t seq = 0;           // grabber's running frame number (0-based, every frame read)
  std::uint64_t source_index = 0;  // frame index as the source numbers it
  TimeNs t_capture_ns = 0;         // capture time: the driver's stamp where the source has one
  TimeNs t_grabbed_ns = 0;         // when the grabber pushed the frame
  std::uint32_t slot = 0;          // FramePool slot holding width*height grey bytes
  std::uint16_t width = 0;
  std::uint16_t height = 0;
};

}  // namespace echosight
