#pragma once
// PulseMatchedFrameSource: a live capture's frames (V4L2, a video stream on a pipe) timed by
// the bridge's frame-sync pulses. A captured frame carries no counter, only the time it
// arrived; the scanner fired its frame-sync pulse one capture latency earlier. So a frame
// takes the pulse nearest to (arrival - latency), where latency starts at the configured
// capture latency and follows the matched frames (a slow average of their residuals); a frame
// whose pulse may still come waits until it could no longer be nearer.
// A frame is used only with a pulse of its own; it is rejected (FrameReject::kNoFrameSync,
// counted by the grabber) when
// - its nearest pulse is more than a quarter frame period (measured between the last two
//   pulses) from (arrival - latency): it was held up on the way, or the bridge is silent
//   (`no_pulse_near`);
// - its pulse was taken by an earlier frame: the capture delivered a frame twice or faster than
//   the scanner makes them (`repeated_frame_sync`).
// Stamping such a frame with a guessed time would put its points in the wrong place.
// Pulses skipped between two matched frames are frames the capture lost
// (`pulses_without_frame`, e.g. a stall). All counted in source_counters().
// Pulse times are host times already (a live CAN source).
//
// Contract: as FrameSource; read() on the grabber thread, no allocation beyond the inner
// source's (OpenCV decoders allocate, see video_capture_source.h).
#include <atomic>
#include <memory>

#include "firmware_bridge/host/trigger_table.h"
#include "pipeline/sources/frame_source.h"

namespace echosight::can {

class PulseMatchedFrameSource final : public FrameSource {
 public:
  PulseMatchedFrameSource(std::unique_ptr<FrameSource> inner,
                          std::shared_ptr<const TriggerTable> triggers, double capture_latency_s);

  const char* name() const override { return inner_->name(); }
  int width() const override { return inner_->width(); }
  int height() const override { return inner_->height(); }
  bool is_live() const override { return true; }
  std::optional<TimeNs> first_timestamp_ns() const override { return std::nullopt; }
  void set_time_shift(TimeNs) override {}
  ReadResult read(std::uint8_t* dst, FrameInfo* info) noexcept override;
  std::vector<std::pair<std::string, std::uint64_t>> source_counters() const override;

  // The capture latency now assumed (configured, then learned), ns.
  TimeNs latency_ns() const { return latency_ns_.load(std::memory_order_relaxed); }

 private:
  static constexpr int kSearchDepth = 64;  // pulses looked at per frame (1 s at 60 Hz)
  TimeNs pulse_period_ns() const noexcept;

  std::unique_ptr<FrameSource> inner_;
  std::shared_ptr<const TriggerTable> triggers_;
  std::atomic<TimeNs> latency_ns_;
  std::uint64_t last_counter_ = 0;
  bool any_matched_ = false;
  std::atomic<std::uint64_t> matched_{0}, repeated_{0}, not_near_{0}, pulses_without_frame_{0};
};

}  // namespace echosight::can
