#include "firmware_bridge/core/bridge_core.h"

#include <cmath>
#include <cstring>

#include "firmware_bridge/core/e2e.h"

namespace echosight::can {

namespace {

const char* const kFaultNames[] = {"bad_crc",   "repeat_counter", "skip_counter",
                                   "short_dlc", "unknown_id",     "error_frame",
                                   "bus_off",   "clock_step",     "silence"};
static_assert(sizeof(kFaultNames) / sizeof(kFaultNames[0]) == static_cast<int>(Fault::kCount));

int table_index(const MessageDef& m) noexcept {
  for (int i = 0; i < message_count(); ++i)
    if (&message_at(i) == &m) return i;
  return 0;
}

}  // namespace

const char* fault_name(Fault f) noexcept { return kFaultNames[static_cast<int>(f)]; }

bool parse_fault(const char* name, Fault* out) noexcept {
  for (int i = 0; i < static_cast<int>(Fault::kCount); ++i)
    if (std::strcmp(name, kFaultNames[i]) == 0) {
      *out = static_cast<Fault>(i);
      return true;
    }
  return false;
}

BridgeCore::BridgeCore(const BridgeConfig& config) noexcept : cfg_(config) {}

void BridgeCore::inject(Fault f, std::int64_t arg) noexcept {
  const int i = static_cast<int>(f);
  switch (f) {
    case Fault::kClockStep:
      clock_step_us_ += arg;
      ++applied_[i];
      break;
    case Fault::kSilence:
      silent_until_us_ = now_ + static_cast<std::uint64_t>(arg > 0 ? arg : 0);
      ++applied_[i];
      break;
    case Fault::kBusOff:
      pending_[i] = arg > 0 ? arg : 1;
      break;
    default:
      pending_[i] += arg > 0 ? arg : 0;
      break;
  }
}

void BridgeCore::handle_rx(const CanFrame& f) noexcept {
  if (f.is_error() || f.id != id::kHostCommand) return;
  const MessageDef& m = *find_message(id::kHostCommand);
  int lost = 0;
  if (f.len != m.len ||
      host_cmd_check_.check(m.data_id, f.data, f.len, &lost) == E2eStatus::kBadCrc) {
    ++commands_rejected_;
    return;
  }
  switch (static_cast<Command>(get_raw(f.data, m.signals[sig::kCommand]))) {
    case Command::kStart:
      state_ = BridgeState::kScanning;
      break;
    case Command::kStop:
      state_ = BridgeState::kIdle;
      break;
    case Command::kMarker:
      ++markers_;
      break;
    case Command::kSetPoseRate: {
      const std::int64_t hz = get_raw(f.data, m.signals[sig::kPoseRate]);
      if (hz == 125 || hz == 500)
        cfg_.pose_rate_hz = static_cast<int>(hz);
      else
        ++commands_rejected_;
      break;
    }
    default:
      ++commands_rejected_;
  }
}

void BridgeCore::emit_raw(const CanFrame& f, CanFrame* out, int* n, int cap) noexcept {
  if (*n < cap && *n < kMaxOut) out[(*n)++] = f;
}

bool BridgeCore::emit(const MessageDef& m, CanFrame* f, CanFrame* out, int* n, int cap) noexcept {
  const int idx = table_index(m);
  std::uint8_t& c = counters_[idx];
  std::uint8_t use = c;
  if (pending_[static_cast<int>(Fault::kRepeatCounter)] > 0) {
    --pending_[static_cast<int>(Fault::kRepeatCounter)];
    ++applied_[static_cast<int>(Fault::kRepeatCounter)];
    use = static_cast<std::uint8_t>((c + kE2eCounterModulo - 1) % kE2eCounterModulo);
  } else if (pending_[static_cast<int>(Fault::kSkipCounter)] > 0) {
    --pending_[static_cast<int>(Fault::kSkipCounter)];
    ++applied_[static_cast<int>(Fault::kSkipCounter)];
    use = static_cast<std::uint8_t>((c + 1) % kE2eCounterModulo);
    c = static_cast<std::uint8_t>((c + 2) % kE2eCounterModulo);
  } else {
    c = static_cast<std::uint8_t>((c + 1) % kE2eCounterModulo);
  }
  protect_frame(m, use, f);
  if (pending_[static_cast<int>(Fault::kBadCrc)] > 0) {
    --pending_[static_cast<int>(Fault::kBadCrc)];
    ++applied_[static_cast<int>(Fault::kBadCrc)];
    f->data[0] ^= 0x5A;
  } else if (pending_[static_cast<int>(Fault::kShortDlc)] > 0) {
    --pending_[static_cast<int>(Fault::kShortDlc)];
    ++applied_[static_cast<int>(Fault::kShortDlc)];
    f->len = static_cast<std::uint8_t>(f->is_fd() ? 32 : 5);
  }
  emit_raw(*f, out, n, cap);
  return true;
}

void BridgeCore::encode_pose(const PoseReading& p, CanFrame* out, int* n, int cap) noexcept {
  const std::uint64_t t = bridge_time_us(p.sample_us);
  double q[4];
  std::memcpy(q, p.orientation_xyzw, sizeof q);
  const double norm = std::sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
  for (double& v : q) v = norm > 0 ? v / norm : 0;
  CanFrame f;
  if (cfg_.fd_pose) {
    const MessageDef& m = *find_message(id::kPoseFd);
    begin_frame(m, &f);
    set_raw(f.data, m.signals[sig::kPoseSeq], pose_seq_);
    set_raw(f.data, m.signals[sig::kSampleTime], static_cast<std::int64_t>(t));
    for (int a = 0; a < 3; ++a) set_physical(f.data, m.signals[sig::kFdPos + a], p.position_m[a]);
    for (int a = 0; a < 4; ++a) set_physical(f.data, m.signals[sig::kFdQuat + a], q[a]);
    emit(m, &f, out, n, cap);
  } else {
    // Smallest three: leave out the largest component (made positive, so >= 1/2 and rebuilt
    // well-conditioned on the host), send the other three in x, y, z, w order.
    int largest = 0;
    for (int a = 1; a < 4; ++a)
      if (std::fabs(q[a]) > std::fabs(q[largest])) largest = a;
    if (q[largest] < 0)
      for (double& v : q) v = -v;
    double kept[3];
    for (int a = 0, k = 0; a < 4; ++a)
      if (a != largest) kept[k++] = q[a];
    const std::uint8_t seq = pose_seq_ & 0x0F;
    const MessageDef& mt = *find_message(id::kPoseTime);
    begin_frame(mt, &f);
    set_raw(f.data, mt.signals[sig::kPoseSeq], seq);
    set_raw(f.data, mt.signals[sig::kSampleTime],
            static_cast<std::int64_t>(t & ((1ULL << 46) - 1)));
    set_raw(f.data, mt.signals[sig::kQuatLargest], largest);
    emit(mt, &f, out, n, cap);
    const double v[6] = {p.position_m[0], p.position_m[1], p.position_m[2],
                         kept[0],         kept[1],         kept[2]};
    const std::uint32_t ids[3] = {id::kPosePosXY, id::kPosePosZQa, id::kPoseQbQc};
    for (int k = 0; k < 3; ++k) {
      const MessageDef& m = *find_message(ids[k]);
      begin_frame(m, &f);
      set_raw(f.data, m.signals[sig::kPoseSeq], seq);
      set_physical(f.data, m.signals[sig::kFirst], v[2 * k]);
      set_physical(f.data, m.signals[sig::kSecond], v[2 * k + 1]);
      emit(m, &f, out, n, cap);
    }
  }
  ++pose_seq_;
  ++poses_sent_;
}

int BridgeCore::step(std::uint64_t now_us, const BridgeInputs& in, CanFrame* out,
                     int cap) noexcept {
  now_ = now_us;
  if (!started_clock_) {
    started_clock_ = true;
    boot_us_ = now_us;
    next_time_sync_us_ = now_us;
    next_heartbeat_us_ = now_us;
    state_ = cfg_.auto_start ? BridgeState::kScanning : BridgeState::kIdle;
  }
  for (int i = 0; i < in.rx_count; ++i) handle_rx(in.rx[i]);
  // Every edge is counted, sent or not (bus-off, silence, stopped): FrameCounter must keep
  // naming the scanner's frame number.
  const std::uint32_t pulse_number = frame_counter_;
  if (in.sync_pulse) ++frame_counter_;
  int n = 0;
  CanFrame f;

  // Bus-off: the controller reports it, stays off the bus, then restarts.
  const int bo = static_cast<int>(Fault::kBusOff);
  if (pending_[bo] > 0 && !bus_off_) {
    bus_off_ = true;
    bus_off_until_us_ = now_us + static_cast<std::uint64_t>(pending_[bo]);
    pending_[bo] = 0;
    ++applied_[bo];
    f = CanFrame{};
    f.flags = CanFrame::kError;
    f.id = err::kBusOff;
    f.len = 8;
    emit_raw(f, out, &n, cap);
    state_ = BridgeState::kBusRecovering;
    tx_errors_ = 255;
    return n;
  }
  if (bus_off_) {
    if (now_us < bus_off_until_us_) return 0;
    bus_off_ = false;
    tx_errors_ = 0;
    state_ = cfg_.auto_start ? BridgeState::kScanning : BridgeState::kIdle;
    f = CanFrame{};
    f.flags = CanFrame::kError;
    f.id = err::kRestarted;
    f.len = 8;
    emit_raw(f, out, &n, cap);
  }
  const bool silent = now_us < silent_until_us_;
  // While silent the firmware runs on (counters advance); nothing reaches the bus.
  CanFrame sink[kMaxOut];
  CanFrame* dst = silent ? sink : out;
  int* cnt = &n;
  int sunk = 0;
  if (silent) cnt = &sunk;
  const int dcap = silent ? kMaxOut : cap;

  const int ef = static_cast<int>(Fault::kErrorFrame);
  while (pending_[ef] > 0 && !silent && n < cap - 1) {
    --pending_[ef];
    ++applied_[ef];
    f = CanFrame{};
    f.flags = CanFrame::kError;
    f.id = err::kController;
    f.len = 8;
    f.data[1] = (applied_[ef] & 1) ? err::kCtrlRxWarning : err::kCtrlRxPassive;
    emit_raw(f, dst, cnt, dcap);
  }
  const int ui = static_cast<int>(Fault::kUnknownId);
  while (pending_[ui] > 0 && !silent && n < cap - 1) {
    --pending_[ui];
    ++applied_[ui];
    f = CanFrame{};
    f.id = 0x555;
    f.len = 8;
    for (int b = 0; b < 8; ++b) f.data[b] = static_cast<std::uint8_t>(0xA5 ^ b);
    emit_raw(f, dst, cnt, dcap);
  }

  // In identifier order, as the controller's priority arbitration would send them.
  const std::uint64_t bt = bridge_time_us(now_us);
  const bool streaming = state_ == BridgeState::kScanning;
  if (in.sync_pulse && streaming) {
    const MessageDef& m = *find_message(id::kFrameSync);
    begin_frame(m, &f);
    set_raw(f.data, m.signals[sig::kFrameCounter], pulse_number & 0xFFFF);
    set_raw(f.data, m.signals[sig::kPulseTime], static_cast<std::int64_t>(bt & 0xFFFFFFFFULL));
    emit(m, &f, dst, cnt, dcap);
  }
  if (now_us >= next_time_sync_us_) {
    next_time_sync_us_ += cfg_.time_sync_period_us;
    if (next_time_sync_us_ <= now_us) next_time_sync_us_ = now_us + cfg_.time_sync_period_us;
    const MessageDef& m = *find_message(id::kTimeSync);
    begin_frame(m, &f);
    set_raw(f.data, m.signals[sig::kSyncSeq], sync_seq_++ & 0x0F);
    set_raw(f.data, m.signals[sig::kBridgeTime], static_cast<std::int64_t>(bt));
    emit(m, &f, dst, cnt, dcap);
  }
  if (in.pose != nullptr && streaming) encode_pose(*in.pose, dst, cnt, dcap);
  if (now_us >= next_heartbeat_us_) {
    next_heartbeat_us_ += cfg_.heartbeat_period_us;
    if (next_heartbeat_us_ <= now_us) next_heartbeat_us_ = now_us + cfg_.heartbeat_period_us;
    const MessageDef& m = *find_message(id::kHeartbeat);
    begin_frame(m, &f);
    set_raw(f.data, m.signals[sig::kState], static_cast<std::int64_t>(state_));
    set_raw(f.data, m.signals[sig::kTxErrors], tx_errors_);
    set_raw(f.data, m.signals[sig::kRxErrors], rx_errors_);
    set_raw(f.data, m.signals[sig::kUptime],
            static_cast<std::int64_t>(((now_us - boot_us_) / 1000) & 0xFFFFFFFFULL));
    emit(m, &f, dst, cnt, dcap);
  }
  return n;
}

}  // namespace echosight::can
