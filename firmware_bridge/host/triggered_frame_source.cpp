#include "firmware_bridge/host/triggered_frame_source.h"

#include <cmath>

namespace echosight::can {

TriggeredFrameSource::TriggeredFrameSource(std::unique_ptr<FrameSource> inner,
                                           std::shared_ptr<const TriggerTable> triggers, double fps,
                                           bool live, double max_wait_s)
    : inner_(std::move(inner)),
      triggers_(std::move(triggers)),
      fps_(fps),
      live_(live),
      max_wait_ns_(ns_from_seconds(max_wait_s)) {
  inner_->set_time_shift(0);
}

std::optional<TimeNs> TriggeredFrameSource::first_timestamp_ns() const {
  if (live_) return std::nullopt;
  std::uint64_t c;
  TimeNs t;
  if (!triggers_->first(&c, &t)) return std::nullopt;
  return t;
}

FrameSource::ReadResult TriggeredFrameSource::read(std::uint8_t* dst, FrameInfo* info) noexcept {
  const TimeNs shift = live_ ? 0 : shift_ns_;
  const std::uint64_t k = next_;
  TimeNs t = 0;
  bool have = triggers_->get(k, &t);
  if (!have) {
    std::uint64_t c0;
    TimeNs t0;
    if (!triggers_->first(&c0, &t0)) {
      if (!live_) return ReadResult::kEnd;  // a log without pulses: nothing to time frames by
      return ReadResult::kRetry;
    }
    std::uint64_t cl;
    TimeNs tl;
    if (triggers_->latest(&cl, &tl)) c0 = cl, t0 = tl;
    const double dk = static_cast<double>(k) - static_cast<double>(c0);
    t = t0 + static_cast<TimeNs>(std::llround(dk * 1e9 / fps_));
    if (live_ && monotonic_ns() < t + max_wait_ns_) return ReadResult::kRetry;
  }
  const ReadResult r = inner_->read(dst, info);
  if (r == ReadResult::kRejected) ++next_;  // the scanner's frame k was consumed all the same
  if (r != ReadResult::kFrame) return r;
  ++next_;
  info->t_capture_ns = t + shift;
  auto& c = have ? triggered_ : untriggered_;
  c.store(c.load(std::memory_order_relaxed) + 1, std::memory_order_relaxed);
  return ReadResult::kFrame;
}

}  // namespace echosight::can
