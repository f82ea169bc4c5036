#pragma once
// Record taps: how the session recorder gets the raw frames and poses without standing in the
// acquisition path. The grabber and the pose reader offer each frame / pose they pass on to a
// tap (a copy: the recorder never holds a pipeline buffer), and the recorder thread drains
// the taps into the MCAP file.
//
// Producer: the grabber (frames), the pose reader (poses). Consumer: the recorder stage.
// - Live runs (a capture card, a robot: nothing can be paused) never wait for the recorder: a
//   full tap loses the copy, counted in `missed`, and the stage goes on.
// - Unpaced replays (`lossless`: a file or the simulator read as fast as the pipeline drains
//   it) wait for tap space instead, as they wait for pool slots, so the recording holds every
//   frame and a replay of it reproduces the run bit for bit.
#include <atomic>
#include <cstdint>
#include <memory>

#include "pipeline/messages/frame_msg.h"
#include "pipeline/messages/pose_sample.h"
#include "pipeline/runtime/frame_pool.h"
#include "pipeline/runtime/spsc_ring.h"

namespace echosight {

struct FrameRecordTap {
  // copies: the recorder's own frame buffers (free ring: producer recorder, consumer grabber);
  // ring: FrameMsg naming a filled copy (producer grabber, consumer recorder).
  FrameRecordTap(std::uint32_t slots, int width, int height, bool lossless_)
      : copies(slots, width, height, nullptr, nullptr), ring(slots), lossless(lossless_) {}
  FramePool copies;
  SpscRing<FrameMsg> ring;
  bool lossless;
  std::atomic<std::uint64_t> missed{0};  // copies lost to a full tap (live runs)
};

struct PoseRecordTap {
  PoseRecordTap(std::size_t depth, bool lossless_) : ring(depth), lossless(lossless_) {}
  SpscRing<PoseSample> ring;
  bool lossless;
  std::atomic<std::uint64_t> missed{0};
};

// One CAN (FD) frame as the pose source received it, for the recording (the bridge's traffic).
struct RawCanFrame {
  TimeNs rx_ns = 0;        // kernel receive stamp, CLOCK_MONOTONIC
  std::uint32_t id = 0;    // 11 or 29 bits
  std::uint8_t flags = 0;  // bit 0 FD, 1 BRS, 2 ESI, 3 extended, 4 RTR, 5 error (can_frame.h)
  std::uint8_t len = 0;    // data bytes, 0..64
  std::uint8_t data[64] = {};
};

// Producer: the CAN pose source (the pose reader's thread); never waits: a live bus.
struct CanRecordTap {
  explicit CanRecordTap(std::size_t depth) : ring(depth) {}
  SpscRing<RawCanFrame> ring;
  std::atomic<std::uint64_t> missed{0};
};

}  // namespace echosight
