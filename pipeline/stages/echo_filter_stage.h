#pragma once
// EchoFilterStage: runs the EchoFilter kernel on each synced frame and returns the frame's
// pool slot to the grabber.
//
// Thread: "echo_filter". Input: synced ring. Outputs: echoes ring, the pool's free ring.
// Frames the synchronizer dropped only have their slot returned (already counted there).
// Drops: no_echo (a frame with no echo on any beam: probe out of the water, blank fan).
#include <atomic>

#include "pipeline/echo/echo_filter.h"
#include "pipeline/messages/echo_batch_msg.h"
#include "pipeline/messages/synced_frame_msg.h"
#include "pipeline/runtime/frame_pool.h"
#include "pipeline/runtime/spsc_ring.h"
#include "pipeline/runtime/stage.h"

namespace echosight {

class EchoFilterStage final : public Stage {
 public:
  EchoFilterStage(EchoFilter* filter, FramePool* pool, SpscRing<SyncedFrameMsg>* in,
                  SpscRing<EchoBatchMsg>* out);
  Step step() noexcept override;
  void finish() noexcept override { out_->close(); }
  const EchoFrameStats& last_stats() const noexcept { return stats_; }
  // First echoes the shadow cue looked past so far (echo.look_past_grey; any thread).
  std::uint64_t looked_past() const noexcept {
    return looked_past_.load(std::memory_order_relaxed);
  }

 private:
  EchoFilter* filter_;
  FramePool* pool_;
  SpscRing<SyncedFrameMsg>* in_;
  SpscRing<EchoBatchMsg>* out_;
  int no_echo_ = 0;
  EchoFrameStats stats_;
  std::atomic<std::uint64_t> looked_past_{0};
};

}  // namespace echosight
