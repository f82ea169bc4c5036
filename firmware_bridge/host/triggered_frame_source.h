#pragma once
// TriggeredFrameSource: frames whose timestamps come from the bridge's frame-sync pulses.
// Frame k of the inner source (the k-th frame the scanner produced since the bridge started
// counting pulses) takes the host time of pulse k from the TriggerTable. While pulse k has not
// arrived yet, read() answers kRetry (nothing is rendered or consumed) until max_wait_s past
// the frame's expected time (the latest pulse received, c, plus (k - c) / fps); after that the
// frame is stamped with the expected time and counted as untriggered. Anchoring on the latest
// pulse rather than the first keeps a late frame's stamp before its successor's real one: the
// first pulse was mapped with the least settled clock estimate, whose error can exceed a frame.
// Live mode (a live CAN source): pulse times are already host times; shift ignored. Replay mode
// (a candump log): pulse times are on the log's clock and set_time_shift applies.
//
// Contract: as FrameSource; read() on the grabber thread, no allocation.
#include <atomic>
#include <memory>

#include "firmware_bridge/host/trigger_table.h"
#include "pipeline/sources/frame_source.h"

namespace echosight::can {

class TriggeredFrameSource final : public FrameSource {
 public:
  TriggeredFrameSource(std::unique_ptr<FrameSource> inner,
                       std::shared_ptr<const TriggerTable> triggers, double fps, bool live,
                       double max_wait_s = 0.2);

  const char* name() const override { return inner_->name(); }
  int width() const override { return inner_->width(); }
  int height() const override { return inner_->height(); }
  bool is_live() const override { return false; }  // frames wait for a free slot
  std::optional<TimeNs> first_timestamp_ns() const override;
  std::optional<std::uint64_t> frame_count() const override { return inner_->frame_count(); }
  ReadResult read(std::uint8_t* dst, FrameInfo* info) noexcept override;

  std::uint64_t triggered() const { return triggered_.load(std::memory_order_relaxed); }
  std::uint64_t untriggered() const { return untriggered_.load(std::memory_order_relaxed); }

 private:
  std::unique_ptr<FrameSource> inner_;
  std::shared_ptr<const TriggerTable> triggers_;
  double fps_;
  bool live_;
  TimeNs max_wait_ns_;
  std::uint64_t next_ = 0;
  std::atomic<std::uint64_t> triggered_{0}, untriggered_{0};
};

}  // namespace echosight::can
