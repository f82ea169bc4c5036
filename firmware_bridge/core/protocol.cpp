#include "firmware_bridge/core/protocol.h"

#include <cmath>
#include <cstring>

#include "firmware_bridge/core/e2e.h"

namespace echosight::can {

namespace {

constexpr double kUm = 1e-6;                     // classic position step, metres
constexpr double kQ23 = 1.1920928955078125e-07;  // 2^-23: classic quaternion step
constexpr double kFdUm = 1e-7;                   // FD position step, metres
constexpr double kQ30 = 9.313225746154785e-10;   // 2^-30: FD quaternion step
constexpr double kU48 = 281474976710655.0;       // 2^48 - 1
constexpr double kU32 = 4294967295.0;
constexpr double kU46 = 70368744177663.0;  // 2^46 - 1

#define ES_E2E(rx)                                     \
  {                                                    \
      "E2E_Crc", 0, 8, true, false, 1, 0, 0, 255, "",  \
  },                                                   \
  {                                                    \
    "E2E_Counter", 8, 4, true, false, 1, 0, 0, 14, "", \
  }

const SignalDef kFrameSyncSignals[] = {
    ES_E2E(Host),
    {"FrameCounter", 16, 16, true, false, 1, 0, 0, 65535, ""},
    {"PulseTime", 32, 32, true, false, 1, 0, 0, kU32, "us"},
};
const SignalDef kTimeSyncSignals[] = {
    ES_E2E(Host),
    {"SyncSeq", 12, 4, true, false, 1, 0, 0, 15, ""},
    {"BridgeTime", 16, 48, true, false, 1, 0, 0, kU48, "us"},
};
const SignalDef kPoseTimeSignals[] = {
    ES_E2E(Host),
    {"PoseSeq", 12, 4, true, false, 1, 0, 0, 15, ""},
    {"SampleTime", 16, 46, true, false, 1, 0, 0, kU46, "us"},
    {"QuatLargest", 62, 2, true, false, 1, 0, 0, 3, ""},
};
const SignalDef kPosePosXYSignals[] = {
    ES_E2E(Host),
    {"PoseSeq", 12, 4, true, false, 1, 0, 0, 15, ""},
    {"PosX", 16, 24, true, true, kUm, 0, -4, 4, "m"},
    {"PosY", 40, 24, true, true, kUm, 0, -4, 4, "m"},
};
const SignalDef kPosePosZQaSignals[] = {
    ES_E2E(Host),
    {"PoseSeq", 12, 4, true, false, 1, 0, 0, 15, ""},
    {"PosZ", 16, 24, true, true, kUm, 0, -4, 4, "m"},
    {"QuatA", 40, 24, true, true, kQ23, 0, -1, 1, ""},
};
const SignalDef kPoseQbQcSignals[] = {
    ES_E2E(Host),
    {"PoseSeq", 12, 4, true, false, 1, 0, 0, 15, ""},
    {"QuatB", 16, 24, true, true, kQ23, 0, -1, 1, ""},
    {"QuatC", 40, 24, true, true, kQ23, 0, -1, 1, ""},
};
const SignalDef kPoseFdSignals[] = {
    ES_E2E(Host),
    {"PoseSeq", 16, 8, true, false, 1, 0, 0, 255, ""},
    {"SampleTime", 24, 48, true, false, 1, 0, 0, kU48, "us"},
    {"PosX", 72, 32, true, true, kFdUm, 0, -4, 4, "m"},
    {"PosY", 104, 32, true, true, kFdUm, 0, -4, 4, "m"},
    {"PosZ", 136, 32, true, true, kFdUm, 0, -4, 4, "m"},
    {"QuatX", 168, 32, true, true, kQ30, 0, -1, 1, ""},
    {"QuatY", 200, 32, true, true, kQ30, 0, -1, 1, ""},
    {"QuatZ", 232, 32, true, true, kQ30, 0, -1, 1, ""},
    {"QuatW", 264, 32, true, true, kQ30, 0, -1, 1, ""},
};
const SignalDef kHostCommandSignals[] = {
    ES_E2E(Bridge),
    {"Command", 12, 4, true, false, 1, 0, 0, 4, ""},
    {"MarkerId", 16, 16, true, false, 1, 0, 0, 65535, ""},
    {"PoseRate", 32, 16, true, false, 1, 0, 0, 1000, "Hz"},
};
const SignalDef kHeartbeatSignals[] = {
    ES_E2E(Host),
    {"State", 12, 4, true, false, 1, 0, 0, 4, ""},
    {"TxErrors", 16, 8, true, false, 1, 0, 0, 255, ""},
    {"RxErrors", 24, 8, true, false, 1, 0, 0, 255, ""},
    {"Uptime", 32, 32, true, false, 1, 0, 0, kU32, "ms"},
};
#undef ES_E2E

#define ES_MSG(name, can_id, len, fd, data_id, cycle, sender, sigs) \
  {                                                                 \
    name, can_id, len, fd, data_id, cycle, sender, sigs,            \
        static_cast<int>(sizeof(sigs) / sizeof(sigs[0]))            \
  }

const MessageDef kMessages[] = {
    ES_MSG("FrameSync", id::kFrameSync, 8, false, 0x4E01, 0, "Bridge", kFrameSyncSignals),
    ES_MSG("TimeSync", id::kTimeSync, 8, false, 0x4E02, 100, "Bridge", kTimeSyncSignals),
    ES_MSG("PoseTime", id::kPoseTime, 8, false, 0x4E10, 8, "Bridge", kPoseTimeSignals),
    ES_MSG("PosePosXY", id::kPosePosXY, 8, false, 0x4E11, 8, "Bridge", kPosePosXYSignals),
    ES_MSG("PosePosZQa", id::kPosePosZQa, 8, false, 0x4E12, 8, "Bridge", kPosePosZQaSignals),
    ES_MSG("PoseQbQc", id::kPoseQbQc, 8, false, 0x4E13, 8, "Bridge", kPoseQbQcSignals),
    ES_MSG("PoseFd", id::kPoseFd, 48, true, 0x4E20, 8, "Bridge", kPoseFdSignals),
    ES_MSG("HostCommand", id::kHostCommand, 8, false, 0x4E30, 0, "Host", kHostCommandSignals),
    ES_MSG("Heartbeat", id::kHeartbeat, 8, false, 0x4E03, 1000, "Bridge", kHeartbeatSignals),
};
#undef ES_MSG
constexpr int kMessageCount = static_cast<int>(sizeof(kMessages) / sizeof(kMessages[0]));

std::uint64_t mask(int bits) noexcept { return bits >= 64 ? ~0ULL : ((1ULL << bits) - 1); }

}  // namespace

int message_count() noexcept { return kMessageCount; }
const MessageDef& message_at(int i) noexcept { return kMessages[i]; }

const MessageDef* find_message(std::uint32_t can_id) noexcept {
  for (const MessageDef& m : kMessages)
    if (m.id == can_id) return &m;
  return nullptr;
}

const SignalDef* find_signal(const MessageDef& m, const char* name) noexcept {
  for (int i = 0; i < m.signal_count; ++i)
    if (std::strcmp(m.signals[i].name, name) == 0) return &m.signals[i];
  return nullptr;
}

std::int64_t get_raw(const std::uint8_t* data, const SignalDef& s) noexcept {
  // Intel byte order: bit b of the signal is bit (start + b) of the little-endian payload.
  std::uint64_t v = 0;
  int bit = s.start_bit, done = 0;
  while (done < s.length) {
    const int byte = bit >> 3, off = bit & 7;
    const int take = (8 - off) < (s.length - done) ? (8 - off) : (s.length - done);
    const std::uint64_t part = (static_cast<std::uint64_t>(data[byte]) >> off) & mask(take);
    v |= part << done;
    done += take;
    bit += take;
  }
  if (s.is_signed && s.length < 64 && (v >> (s.length - 1)) & 1) v |= ~mask(s.length);
  return static_cast<std::int64_t>(v);
}

void set_raw(std::uint8_t* data, const SignalDef& s, std::int64_t raw) noexcept {
  const std::uint64_t v = static_cast<std::uint64_t>(raw) & mask(s.length);
  int bit = s.start_bit, done = 0;
  while (done < s.length) {
    const int byte = bit >> 3, off = bit & 7;
    const int take = (8 - off) < (s.length - done) ? (8 - off) : (s.length - done);
    const std::uint8_t m = static_cast<std::uint8_t>(mask(take) << off);
    const std::uint8_t part = static_cast<std::uint8_t>(((v >> done) & mask(take)) << off);
    data[byte] = static_cast<std::uint8_t>((data[byte] & ~m) | part);
    done += take;
    bit += take;
  }
}

double get_physical(const std::uint8_t* data, const SignalDef& s) noexcept {
  const std::int64_t r = get_raw(data, s);
  const double raw =
      s.is_signed ? static_cast<double>(r) : static_cast<double>(static_cast<std::uint64_t>(r));
  return raw * s.factor + s.offset;
}

bool in_range(const SignalDef& s, double v) noexcept {
  return std::isfinite(v) && v >= s.min && v <= s.max;
}

bool set_physical(std::uint8_t* data, const SignalDef& s, double value) noexcept {
  const bool ok = in_range(s, value);
  double raw = std::isfinite(value) ? std::nearbyint((value - s.offset) / s.factor) : 0.0;
  const double hi = s.is_signed ? std::ldexp(1.0, s.length - 1) - 1 : std::ldexp(1.0, s.length) - 1;
  const double lo = s.is_signed ? -std::ldexp(1.0, s.length - 1) : 0.0;
  if (raw > hi) raw = hi;
  if (raw < lo) raw = lo;
  if (s.is_signed)
    set_raw(data, s, static_cast<std::int64_t>(raw));
  else
    set_raw(data, s, static_cast<std::int64_t>(static_cast<std::uint64_t>(raw)));
  return ok;
}

void begin_frame(const MessageDef& m, CanFrame* f) noexcept {
  f->id = m.id;
  f->len = m.len;
  f->flags = m.fd ? static_cast<std::uint8_t>(CanFrame::kFd | CanFrame::kBrs) : 0;
  std::memset(f->data, 0, sizeof f->data);
}

void protect_frame(const MessageDef& m, std::uint8_t counter, CanFrame* f) noexcept {
  e2e_protect(m.data_id, counter, f->data, f->len);
}

}  // namespace echosight::can
