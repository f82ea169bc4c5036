#pragma once
// GrabberStage: reads frames from a FrameSource into FramePool slots and pushes FrameMsg.
//
// Thread: "grabber". Inputs: the source, the pool's free ring. Output: frames ring.
// Replays (files, simulator) are paced to their timestamps when `pace` is set (the scanner's
// real rate) and otherwise run as fast as the pipeline drains them; they wait for a free slot,
// so nothing is lost. Live sources drop the frame (counted "no_buffer") when the pool is
// exhausted: a capture card cannot be paused.
// Drops by reason: the FrameReject reasons of the source, plus no_buffer.
// source_gaps(): frames missing from the source's own numbering (FrameInfo::source_index
// jumping forward): frames the scanner made that never reached us. Not counted as `in`.
#include <atomic>

#include "pipeline/messages/frame_msg.h"
#include "pipeline/messages/record_taps.h"
#include "pipeline/runtime/frame_pool.h"
#include "pipeline/runtime/stage.h"
#include "pipeline/sources/frame_source.h"

namespace echosight {

class GrabberStage final : public Stage {
 public:
  GrabberStage(FrameSource* source, FramePool* pool, SpscRing<FrameMsg>* out, bool pace,
               const std::atomic<bool>* stop, std::uint8_t* scratch);
  // The pool is made after the stage (its free ring wakes this stage); set it before start.
  void set_pool(FramePool* pool) noexcept { pool_ = pool; }
  // Before start: every frame passed on is also copied to each frame tap (record_taps.h: the
  // session recorder, the OpenIGTLink server); a lossless tap holds the source back until it
  // has room. At most kMaxTaps.
  static constexpr int kMaxTaps = 2;
  void add_frame_tap(FrameRecordTap* tap) noexcept {
    if (n_taps_ < kMaxTaps) taps_[n_taps_++] = tap;
  }
  Step step() noexcept override;
  void finish() noexcept override {
    out_->close();
    for (int i = 0; i < n_taps_; ++i) taps_[i]->ring.close();
  }
  TimeNs idle_wait_ns() const noexcept override { return 5'000'000; }
  bool source_ended() const noexcept { return ended_.load(std::memory_order_acquire); }
  std::uint64_t source_gaps() const noexcept { return gaps_.load(std::memory_order_relaxed); }

 private:
  void note_index(std::uint64_t index) noexcept;
  void copy_to_tap(FrameRecordTap* tap, const FrameMsg& m) noexcept;
  FrameSource* source_;
  FramePool* pool_;
  SpscRing<FrameMsg>* out_;
  bool pace_;
  const std::atomic<bool>* stop_;
  std::uint8_t* scratch_;  // live sources read here when no slot is free
  FrameRecordTap* taps_[kMaxTaps] = {};
  int n_taps_ = 0;
  int reject_reason_[static_cast<int>(FrameReject::kCount)] = {};
  int no_buffer_ = 0;
  std::uint64_t seq_ = 0;
  TimeNs last_t_ = INT64_MIN;
  std::atomic<bool> ended_{false};
  std::uint64_t next_index_ = 0;  // the source_index expected next
  bool have_index_ = false;
  std::atomic<std::uint64_t> gaps_{0};
};

}  // namespace echosight
