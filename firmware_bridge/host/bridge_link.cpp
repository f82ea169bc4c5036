#include "firmware_bridge/host/bridge_link.h"

#include <algorithm>

namespace echosight::can {

namespace {

PoseReject as_pose_reject(CanReject r) noexcept {
  switch (r) {
    case CanReject::kOutOfRange:
      return PoseReject::kInvalid;
    case CanReject::kStale:
      return PoseReject::kOutOfOrder;
    case CanReject::kDuplicate:
      return PoseReject::kDuplicate;
    default:
      return PoseReject::kMalformed;  // CRC, counter, length, assembly: the frame is unusable
  }
}

}  // namespace

BridgeLink::BridgeLink(const ClockOffsetEstimator::Params& clock)
    : clock_(clock), triggers_(std::make_shared<TriggerTable>()) {}

void BridgeLink::push(const Entry& e) noexcept {
  if (count_ == kQueue) {  // the pose reader fell far behind: drop the oldest, counted
    head_ = (head_ + 1) % kQueue;
    --count_;
    overflows_.store(overflows_.load(std::memory_order_relaxed) + 1, std::memory_order_relaxed);
  }
  queue_[(head_ + count_) % kQueue] = e;
  ++count_;
}

bool BridgeLink::pop(Entry* out) noexcept {
  while (count_ > 0) {
    *out = queue_[head_];
    head_ = (head_ + 1) % kQueue;
    --count_;
    TimeNs host = 0;
    const TimeNs bridge_ns = static_cast<TimeNs>(out->bridge_us) * 1000;
    const bool mapped = clock_.to_host(bridge_ns, &host);
    if (mapped) host = monotone(bridge_ns, host);
    if (out->trigger) {
      if (mapped) triggers_->put(out->pose.seq, host);
      continue;
    }
    if (out->result == PoseSource::ReadResult::kPose && mapped) out->pose.t_sample_ns = host;
    return true;
  }
  return false;
}

TimeNs BridgeLink::monotone(TimeNs bridge_ns, TimeNs estimate_ns) noexcept {
  if (!have_mapped_ || clock_.resets() != mapped_resets_) {  // a new bridge clock starts afresh
    have_mapped_ = true;
    mapped_resets_ = clock_.resets();
    last_bridge_ns_ = bridge_ns;
    last_host_ns_ = estimate_ns;
    return estimate_ns;
  }
  // An entry a little behind the last one (a pose sampled just before the pulse queued ahead of
  // it) goes on the same line, and does not move it.
  if (bridge_ns < last_bridge_ns_)
    return std::max(estimate_ns, last_host_ns_ - (last_bridge_ns_ - bridge_ns));
  const TimeNs floor =
      last_host_ns_ +
      static_cast<TimeNs>(static_cast<double>(bridge_ns - last_bridge_ns_) * (1.0 - kSlewFraction));
  const TimeNs host = std::max(estimate_ns, floor);
  if (host - estimate_ns > kSlewCounted)
    slewed_.store(slewed_.load(std::memory_order_relaxed) + 1, std::memory_order_relaxed);
  last_bridge_ns_ = bridge_ns;
  last_host_ns_ = host;
  return host;
}

void BridgeLink::handle(const CanFrame& f, TimeNs rx_ns) noexcept {
  ++frame_no_;
  const DecodedEvent e = decoder_.decode(f);
  const std::uint64_t resets_before = clock_.resets();
  // A classic pose's clock pair is its first part's receive stamp: that part leaves right
  // after the sample; the last part waits behind the other three on the bus.
  if (e.kind == DecodedEvent::Kind::kNothing && f.id == id::kPoseTime) pose_rx_ns_ = rx_ns;
  switch (e.kind) {
    case DecodedEvent::Kind::kTimeSync:
      clock_.feed(static_cast<TimeNs>(e.bridge_us) * 1000, rx_ns);
      break;
    case DecodedEvent::Kind::kFrameSync: {
      // Sent at the edge: its stamp pairs with the pulse time like a time sync.
      clock_.feed(static_cast<TimeNs>(e.pulse_us) * 1000, rx_ns);
      Entry en;
      en.trigger = true;
      en.bridge_us = e.pulse_us;
      en.pose.seq = e.frame_counter;
      push(en);
      break;
    }
    case DecodedEvent::Kind::kPose: {
      const TimeNs bridge_ns = static_cast<TimeNs>(e.pose.sample_us) * 1000;
      clock_.feed(bridge_ns, f.id == id::kPoseFd ? rx_ns : pose_rx_ns_);
      Entry en;
      en.result = PoseSource::ReadResult::kPose;
      en.bridge_us = e.pose.sample_us;
      en.pose.seq = e.pose_seq;
      en.pose.t_published_ns = rx_ns;
      for (int a = 0; a < 3; ++a) en.pose.position_m[a] = e.pose.position_m[a];
      for (int a = 0; a < 4; ++a) en.pose.orientation_xyzw[a] = e.pose.orientation_xyzw[a];
      en.where = frame_no_;
      push(en);
      break;
    }
    case DecodedEvent::Kind::kRejected:
      if (e.pose_frame) {
        Entry en;
        en.result = PoseSource::ReadResult::kRejected;
        en.why = as_pose_reject(e.reject);
        en.where = frame_no_;
        push(en);
      }
      break;
    case DecodedEvent::Kind::kBusError:
      if (e.error_class & err::kBusOff) bus_off_.store(1, std::memory_order_relaxed);
      if (e.error_class & err::kRestarted) bus_off_.store(0, std::memory_order_relaxed);
      break;
    default:
      break;
  }
  if (clock_.resets() != resets_before)
    clock_resets_.store(clock_.resets(), std::memory_order_relaxed);
}

std::vector<std::pair<std::string, std::uint64_t>> BridgeLink::counters() const {
  const CanDecoder::Stats& s = decoder_.stats();
  auto v = [](const std::atomic<std::uint64_t>& a) { return a.load(std::memory_order_relaxed); };
  std::vector<std::pair<std::string, std::uint64_t>> out = {
      {"frames", v(s.frames)},
      {"poses", v(s.poses)},
      {"frame_syncs", v(s.frame_syncs)},
      {"time_syncs", v(s.time_syncs)},
      {"heartbeats", v(s.heartbeats)},
      {"counter_gaps", v(s.counter_gaps)},
      {"frames_lost", v(s.frames_lost)},
      {"error_frames", v(s.error_frames)},
      {"bus_off", v(s.bus_off)},
      {"restarted", v(s.restarted)},
      {"error_passive", v(s.error_passive)},
      {"error_warning", v(s.error_warning)},
      {"controller_overflow", v(s.controller_overflow)},
      {"bridge_state", v(s.bridge_state)},
      {"bridge_tx_errors", v(s.bridge_tx_errors)},
      {"clock_steps_back", v(s.clock_steps_back)},
      {"clock_resets", clock_resets_.load(std::memory_order_relaxed)},
      {"clock_slewed", slewed_.load(std::memory_order_relaxed)},
      {"queue_overflows", overflows_.load(std::memory_order_relaxed)},
  };
  for (int r = 1; r < static_cast<int>(CanReject::kCount); ++r)
    out.emplace_back(std::string("rejected_") + can_reject_name(static_cast<CanReject>(r)),
                     v(s.rejects[r]));
  return out;
}

}  // namespace echosight::can
