#include "firmware_bridge/host/can_decoder.h"

#include <cmath>

namespace echosight::can {

namespace {

const char* const kRejectNames[] = {
    "none",         "unknown_id",  "remote_frame",     "wrong_length",
    "bad_crc",      "bad_counter", "repeated_counter", "incomplete_pose",
    "out_of_range", "stale",       "duplicate"};
static_assert(sizeof(kRejectNames) / sizeof(kRejectNames[0]) ==
              static_cast<int>(CanReject::kCount));

int table_index(const MessageDef* m) noexcept {
  for (int i = 0; i < message_count(); ++i)
    if (&message_at(i) == m) return i;
  return 0;
}

void bump(std::atomic<std::uint64_t>& c, std::uint64_t n = 1) noexcept {
  c.store(c.load(std::memory_order_relaxed) + n, std::memory_order_relaxed);  // one writer
}

bool is_pose_id(std::uint32_t id) noexcept {
  return id == id::kPoseTime || id == id::kPosePosXY || id == id::kPosePosZQa ||
         id == id::kPoseQbQc || id == id::kPoseFd;
}

}  // namespace

const char* can_reject_name(CanReject r) noexcept { return kRejectNames[static_cast<int>(r)]; }

DecodedEvent CanDecoder::reject(DecodedEvent e, CanReject r) noexcept {
  e.kind = DecodedEvent::Kind::kRejected;
  e.reject = r;
  bump(stats_.rejects[static_cast<int>(r)]);
  return e;
}

std::uint64_t CanDecoder::widen(std::uint64_t raw, int bits) noexcept {
  if (!have_bridge_time_ || bits >= 64) return raw;
  const std::uint64_t span = 1ULL << bits, m = span - 1;
  std::uint64_t v = (last_bridge_us_ & ~m) | (raw & m);
  // The nearest value to the last bridge time with these low bits.
  if (v + span / 2 < last_bridge_us_)
    v += span;
  else if (v > last_bridge_us_ + span / 2 && v >= span)
    v -= span;
  return v;
}

DecodedEvent CanDecoder::finish_pose(DecodedEvent e) noexcept {
  const double* q = e.pose.orientation_xyzw;
  for (int a = 0; a < 4; ++a)
    if (!std::isfinite(q[a])) return reject(e, CanReject::kOutOfRange);
  // The 2^-30 steps of PoseFd leave |q|^2 within ~1e-8 of 1 and the classic rebuild makes it 1:
  // anything further off is not a rotation (a corrupted or mis-encoded sample; the fuzz
  // target checks no such pose gets through). Accepted ones are made exactly unit.
  const double n2 = q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3];
  if (!(std::fabs(n2 - 1.0) <= kUnitNormTolerance)) return reject(e, CanReject::kOutOfRange);
  const double inv = 1.0 / std::sqrt(n2);
  for (int a = 0; a < 4; ++a) e.pose.orientation_xyzw[a] *= inv;
  if (have_last_pose_ && e.pose.sample_us < last_pose_us_) {
    // A little older: a stale sample. Much older: the bridge clock went back (restart, clock
    // step); accept it and start over from it (the clock estimator resets too).
    if (last_pose_us_ - e.pose.sample_us < kClockStepUs) return reject(e, CanReject::kStale);
    bump(stats_.clock_steps_back);
  }
  if (have_last_pose_ && e.pose.sample_us == last_pose_us_) return reject(e, CanReject::kDuplicate);
  have_last_pose_ = true;
  last_pose_us_ = e.pose.sample_us;
  e.kind = DecodedEvent::Kind::kPose;
  e.pose_seq = pose_count_++;
  bump(stats_.poses);
  return e;
}

DecodedEvent CanDecoder::decode(const CanFrame& f) noexcept {
  bump(stats_.frames);
  DecodedEvent e;
  if (f.is_error()) {
    bump(stats_.error_frames);
    e.kind = DecodedEvent::Kind::kBusError;
    e.error_class = f.id;
    e.error_detail = f.len > 1 ? f.data[1] : 0;
    if (f.id & err::kBusOff) {
      bump(stats_.bus_off);
      reset_assembly();
    }
    if (f.id & err::kRestarted) bump(stats_.restarted);
    if (f.id & err::kController) {
      if (e.error_detail & (err::kCtrlRxPassive | err::kCtrlTxPassive)) bump(stats_.error_passive);
      if (e.error_detail & (err::kCtrlRxWarning | err::kCtrlTxWarning)) bump(stats_.error_warning);
      if (e.error_detail & (err::kCtrlRxOverflow | err::kCtrlTxOverflow))
        bump(stats_.controller_overflow);
    }
    return e;
  }
  e.pose_frame = is_pose_id(f.id) && !(f.flags & CanFrame::kExtended);
  if (f.flags & CanFrame::kRtr) return reject(e, CanReject::kRemoteFrame);
  const MessageDef* m = (f.flags & CanFrame::kExtended) ? nullptr : find_message(f.id);
  if (m == nullptr || m->sender[0] != 'B') return reject(e, CanReject::kUnknownId);
  if (f.len != m->len || f.is_fd() != m->fd) return reject(e, CanReject::kWrongLength);
  int lost = 0;
  switch (checkers_[table_index(m)].check(m->data_id, f.data, f.len, &lost)) {
    case E2eStatus::kBadCrc:
      return reject(e, CanReject::kBadCrc);
    case E2eStatus::kBadCounter:
      return reject(e, CanReject::kBadCounter);
    case E2eStatus::kRepeated:
      return reject(e, CanReject::kRepeatedCounter);
    case E2eStatus::kWrongSequence:
      bump(stats_.counter_gaps);
      bump(stats_.frames_lost, static_cast<std::uint64_t>(lost));
      break;
    case E2eStatus::kOk:
      break;
  }
  // Every physical signal within its DBC range.
  for (int i = 2; i < m->signal_count; ++i)
    if (!in_range(m->signals[i], get_physical(f.data, m->signals[i])))
      return reject(e, CanReject::kOutOfRange);

  const SignalDef* s = m->signals;
  switch (m->id) {
    case id::kTimeSync: {
      e.bridge_us = static_cast<std::uint64_t>(get_raw(f.data, s[sig::kBridgeTime]));
      have_bridge_time_ = true;
      last_bridge_us_ = e.bridge_us;
      e.kind = DecodedEvent::Kind::kTimeSync;
      bump(stats_.time_syncs);
      return e;
    }
    case id::kFrameSync: {
      const auto raw_counter = static_cast<std::uint64_t>(get_raw(f.data, s[sig::kFrameCounter]));
      std::uint64_t c = raw_counter;
      if (have_frame_counter_) {
        c = (last_frame_counter_ & ~0xFFFFULL) | raw_counter;
        if (c < last_frame_counter_) c += 0x10000;  // counts up; a smaller value wrapped
      }
      have_frame_counter_ = true;
      last_frame_counter_ = c;
      e.frame_counter = c;
      e.pulse_us = widen(static_cast<std::uint64_t>(get_raw(f.data, s[sig::kPulseTime])), 32);
      e.kind = DecodedEvent::Kind::kFrameSync;
      bump(stats_.frame_syncs);
      return e;
    }
    case id::kHeartbeat: {
      e.state = static_cast<BridgeState>(get_raw(f.data, s[sig::kState]));
      stats_.bridge_state.store(static_cast<std::uint64_t>(e.state), std::memory_order_relaxed);
      stats_.bridge_tx_errors.store(static_cast<std::uint64_t>(get_raw(f.data, s[sig::kTxErrors])),
                                    std::memory_order_relaxed);
      stats_.bridge_rx_errors.store(static_cast<std::uint64_t>(get_raw(f.data, s[sig::kRxErrors])),
                                    std::memory_order_relaxed);
      e.kind = DecodedEvent::Kind::kHeartbeat;
      bump(stats_.heartbeats);
      return e;
    }
    case id::kPoseFd: {
      e.pose.sample_us = static_cast<std::uint64_t>(get_raw(f.data, s[sig::kSampleTime]));
      for (int a = 0; a < 3; ++a) e.pose.position_m[a] = get_physical(f.data, s[sig::kFdPos + a]);
      for (int a = 0; a < 4; ++a)
        e.pose.orientation_xyzw[a] = get_physical(f.data, s[sig::kFdQuat + a]);
      have_bridge_time_ = true;
      last_bridge_us_ = e.pose.sample_us;
      return finish_pose(e);
    }
    case id::kPoseTime: {
      if (have_time_ || parts_ != 0)
        bump(stats_.rejects[static_cast<int>(CanReject::kIncompletePose)]);
      have_time_ = true;
      parts_ = 0;
      seq_ = static_cast<std::uint8_t>(get_raw(f.data, s[sig::kPoseSeq]));
      partial_.sample_us =
          widen(static_cast<std::uint64_t>(get_raw(f.data, s[sig::kSampleTime])), 46);
      largest_ = static_cast<std::uint8_t>(get_raw(f.data, s[sig::kQuatLargest]));
      have_bridge_time_ = true;
      last_bridge_us_ = partial_.sample_us;
      return e;  // kNothing: waiting for the other parts
    }
    default: {  // PosePosXY, PosePosZQa, PoseQbQc: parts 1..3, in order
      const int part = static_cast<int>(m->id - id::kPoseTime);
      const auto seq = static_cast<std::uint8_t>(get_raw(f.data, s[sig::kPoseSeq]));
      if (!have_time_ || seq != seq_ || parts_ != part - 1) {
        reset_assembly();
        return reject(e, CanReject::kIncompletePose);
      }
      const double a = get_physical(f.data, s[sig::kFirst]);
      const double b = get_physical(f.data, s[sig::kSecond]);
      double* p = partial_.position_m;
      if (part == 1) {
        p[0] = a;
        p[1] = b;
      } else if (part == 2) {
        p[2] = a;
        kept_[0] = b;
      } else {
        kept_[1] = a;
        kept_[2] = b;
      }
      parts_ = static_cast<std::uint8_t>(part);
      if (part < 3) return e;
      reset_assembly();
      // Smallest three: the left-out component is the largest, positive.
      const double v = 1.0 - kept_[0] * kept_[0] - kept_[1] * kept_[1] - kept_[2] * kept_[2];
      double* q = partial_.orientation_xyzw;
      for (int c = 0, k = 0; c < 4; ++c) q[c] = c == largest_ ? 0.0 : kept_[k++];
      if (v < 0.25 - 1e-6) {  // the largest of four unit components is at least 1/2
        e.pose = partial_;
        return reject(e, CanReject::kOutOfRange);
      }
      q[largest_] = std::sqrt(v);
      e.pose = partial_;
      return finish_pose(e);
    }
  }
}

}  // namespace echosight::can
