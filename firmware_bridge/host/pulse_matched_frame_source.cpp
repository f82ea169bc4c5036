#include "firmware_bridge/host/pulse_matched_frame_source.h"

#include <thread>

namespace echosight::can {

PulseMatchedFrameSource::PulseMatchedFrameSource(std::unique_ptr<FrameSource> inner,
                                                 std::shared_ptr<const TriggerTable> triggers,
                                                 double capture_latency_s)
    : inner_(std::move(inner)),
      triggers_(std::move(triggers)),
      latency_ns_(ns_from_seconds(capture_latency_s)) {}

std::vector<std::pair<std::string, std::uint64_t>> PulseMatchedFrameSource::source_counters()
    const {
  auto v = inner_->source_counters();
  v.emplace_back("matched", matched_.load(std::memory_order_relaxed));
  v.emplace_back("repeated_frame_sync", repeated_.load(std::memory_order_relaxed));
  v.emplace_back("no_pulse_near", not_near_.load(std::memory_order_relaxed));
  v.emplace_back("pulses_without_frame", pulses_without_frame_.load(std::memory_order_relaxed));
  v.emplace_back("capture_latency_us",
                 static_cast<std::uint64_t>(std::max<TimeNs>(0, latency_ns()) / 1000));
  return v;
}

// 0 until two consecutive pulses have been seen.
TimeNs PulseMatchedFrameSource::pulse_period_ns() const noexcept {
  std::uint64_t c;
  TimeNs t1, t0;
  if (!triggers_->latest(&c, &t1) || c == 0 || !triggers_->get(c - 1, &t0) || t1 <= t0) return 0;
  return t1 - t0;
}

FrameSource::ReadResult PulseMatchedFrameSource::read(std::uint8_t* dst, FrameInfo* info) noexcept {
  const ReadResult r = inner_->read(dst, info);
  if (r != ReadResult::kFrame) return r;
  const TimeNs latency = latency_ns();
  const TimeNs fired = info->t_capture_ns - latency;
  std::uint64_t c = 0;
  TimeNs t = 0, off = 0, tolerance = 0;
  bool near = false;
  for (;;) {
    tolerance = pulse_period_ns() / 4;
    const TimeNs now = monotonic_ns();
    near = false;
    if (tolerance > 0 && triggers_->nearest(fired, kSearchDepth, &c, &t)) {
      off = fired - t;
      const TimeNs d = off < 0 ? -off : off;
      near = d <= tolerance;
      // A pulse after `fired` that is nearer than this one would have come by fired + d.
      if (near && (t >= fired || now >= fired + d)) break;
    }
    if (now > fired + (tolerance > 0 ? tolerance : ns_from_seconds(0.05))) break;
    std::this_thread::sleep_for(std::chrono::microseconds(200));
  }
  auto bump = [](std::atomic<std::uint64_t>& a, std::uint64_t n = 1) {
    a.store(a.load(std::memory_order_relaxed) + n, std::memory_order_relaxed);
  };
  if (!near || (any_matched_ && c <= last_counter_)) {
    bump(near ? repeated_ : not_near_);
    info->reject = FrameReject::kNoFrameSync;
    return ReadResult::kRejected;
  }
  if (any_matched_ && c > last_counter_ + 1) bump(pulses_without_frame_, c - last_counter_ - 1);
  any_matched_ = true;
  last_counter_ = c;
  info->t_capture_ns = t;
  // Follow the capture path's real latency slowly (1/16 of each residual), so one late frame
  // moves it little and a steady offset is absorbed within a second.
  latency_ns_.store(latency + off / 16, std::memory_order_relaxed);
  bump(matched_);
  return ReadResult::kFrame;
}

}  // namespace echosight::can
