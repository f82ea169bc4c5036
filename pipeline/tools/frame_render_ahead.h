#pragma once
// FrameRenderAhead: a thread that reads a frame source (the simulator's renderer) ahead of
// the one that sends its frames on a clock, so a paced output is late only when rendering
// falls behind for longer than the buffered frames last, not at every slow frame. A scanner's
// video output keeps its schedule; the renderer's time per frame varies with the scene and
// with what else the machine runs.
//
// Contract
// - The constructor allocates `depth` frame buffers and both rings; nothing allocates after.
// - start() once; then one consumer thread calls next() / release() in turn: next() waits up
//   to timeout_ns for the next frame and returns kFrame (img and info set), kRejected (info
//   set, no image), kEnd (the source ended) or kRetry (nothing yet); release() hands the
//   buffer of the last kFrame back. stop() (or the destructor) ends the thread.
// - Frames come out in the order the source gave them; the source is read by the render
//   thread only. `before_read`, when given, runs on the render thread before each read (a
//   paced writer skips there what it could no longer send on time).
#include <atomic>
#include <cstdint>
#include <functional>
#include <memory>
#include <thread>

#include "pipeline/runtime/doorbell.h"
#include "pipeline/runtime/spsc_ring.h"
#include "pipeline/sources/frame_source.h"

namespace echosight {

class FrameRenderAhead {
 public:
  FrameRenderAhead(FrameSource& source, std::size_t depth,
                   std::function<void()> before_read = nullptr);
  ~FrameRenderAhead();
  FrameRenderAhead(const FrameRenderAhead&) = delete;
  FrameRenderAhead& operator=(const FrameRenderAhead&) = delete;

  void start();
  void stop() noexcept;
  FrameSource::ReadResult next(const std::uint8_t** img, FrameInfo* info,
                               TimeNs timeout_ns) noexcept;
  void release() noexcept;
  // Most frames ever waiting, rendered and not yet sent.
  std::uint64_t high_water() const noexcept { return ready_.high_water(); }

 private:
  struct Rendered {
    std::uint32_t buffer;
    FrameSource::ReadResult result;
    FrameInfo info;
  };
  void render_loop() noexcept;

  FrameSource& source_;
  std::function<void()> before_read_;
  std::size_t frame_bytes_;
  std::unique_ptr<std::uint8_t[]> buffers_;
  Doorbell ready_bell_, free_bell_;
  SpscRing<Rendered> ready_;      // render thread -> consumer
  SpscRing<std::uint32_t> free_;  // consumer -> render thread
  std::uint32_t held_ = UINT32_MAX;
  std::atomic<bool> stop_{false};
  std::thread thread_;
};

}  // namespace echosight
