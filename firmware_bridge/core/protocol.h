#pragma once
// The bridge protocol as the codec knows it: every message and signal of
// firmware_bridge/echosight_bridge.dbc (the single source of truth; tests/unit/can_dbc_test.cpp
// parses the DBC and checks this table against it signal by signal), and the pack / unpack of
// signals by that table. Every signal is little-endian (Intel, DBC "@1").
// Portable: no OS calls, no heap, no exceptions; the table is constant data.
#include <cstdint>

#include "firmware_bridge/core/can_frame.h"

namespace echosight::can {

struct SignalDef {
  const char* name;
  std::uint16_t start_bit;  // DBC start bit (Intel: the least significant bit)
  std::uint8_t length;      // bits, 1..64
  bool little_endian;       // always true here (DBC @1)
  bool is_signed;           // two's complement (DBC "-")
  double factor, offset;    // physical = raw * factor + offset
  double min, max;          // physical range; outside it the value is rejected
  const char* unit;
};

struct MessageDef {
  const char* name;
  std::uint32_t id;        // 11-bit standard identifier
  std::uint8_t len;        // payload bytes (DBC DLC field: bytes)
  bool fd;                 // sent as a CAN FD frame
  std::uint16_t data_id;   // E2E data ID (DBC attribute E2EDataId)
  std::uint16_t cycle_ms;  // nominal period (DBC GenMsgCycleTime; 0 = on event)
  const char* sender;      // DBC node
  const SignalDef* signals;
  int signal_count;
};

// Identifiers.
namespace id {
constexpr std::uint32_t kFrameSync = 0x100;
constexpr std::uint32_t kTimeSync = 0x101;
constexpr std::uint32_t kPoseTime = 0x110;
constexpr std::uint32_t kPosePosXY = 0x111;
constexpr std::uint32_t kPosePosZQa = 0x112;
constexpr std::uint32_t kPoseQbQc = 0x113;
constexpr std::uint32_t kPoseFd = 0x120;
constexpr std::uint32_t kHostCommand = 0x180;
constexpr std::uint32_t kHeartbeat = 0x700;
}  // namespace id

// Message table (in the DBC's order) and lookup by identifier (nullptr: not ours).
int message_count() noexcept;
const MessageDef& message_at(int i) noexcept;
const MessageDef* find_message(std::uint32_t can_id) noexcept;
// Signal of a message by name (nullptr when absent). Not for hot paths: use the index constants.
const SignalDef* find_signal(const MessageDef& m, const char* name) noexcept;

// Raw bits of a signal (sign-extended when signed) and the physical value.
std::int64_t get_raw(const std::uint8_t* data, const SignalDef& s) noexcept;
void set_raw(std::uint8_t* data, const SignalDef& s, std::int64_t raw) noexcept;
double get_physical(const std::uint8_t* data, const SignalDef& s) noexcept;
// Rounds to the nearest raw step and clamps to the signal's raw range; false when the value
// was outside [min, max] or not finite (then the clamped value is written).
bool set_physical(std::uint8_t* data, const SignalDef& s, double value) noexcept;
bool in_range(const SignalDef& s, double value) noexcept;

// Signal indices within their message (the table's order = the DBC's order).
namespace sig {
constexpr int kCrc = 0, kCounter = 1;
constexpr int kFrameCounter = 2, kPulseTime = 3;           // FrameSync
constexpr int kSyncSeq = 2, kBridgeTime = 3;               // TimeSync
constexpr int kPoseSeq = 2, kSampleTime = 3;               // PoseTime, PoseFd
constexpr int kQuatLargest = 4;                            // PoseTime
constexpr int kFirst = 3, kSecond = 4;                     // PosePosXY, PosePosZQa, PoseQbQc
constexpr int kFdPos = 4, kFdQuat = 7;                     // PoseFd: PosX..PosZ, QuatX..QuatW
constexpr int kCommand = 2, kMarkerId = 3, kPoseRate = 4;  // HostCommand
constexpr int kState = 2, kTxErrors = 3, kRxErrors = 4, kUptime = 5;  // Heartbeat
}  // namespace sig

enum class Command : std::uint8_t {
  kNone = 0,
  kStart = 1,
  kStop = 2,
  kMarker = 3,
  kSetPoseRate = 4
};
enum class BridgeState : std::uint8_t {
  kBoot = 0,
  kIdle = 1,
  kScanning = 2,
  kFault = 3,
  kBusRecovering = 4
};

// One pose as the bridge samples it: bridge-clock microseconds, TrackedToBase.
struct PoseReading {
  std::uint64_t sample_us = 0;
  double position_m[3] = {0, 0, 0};
  double orientation_xyzw[4] = {0, 0, 0, 1};
};

// Starts a frame of message m (id, len, FD flag, zeroed payload).
void begin_frame(const MessageDef& m, CanFrame* f) noexcept;
// Fills counter and CRC (E2E, core/e2e.h) with m's data ID.
void protect_frame(const MessageDef& m, std::uint8_t counter, CanFrame* f) noexcept;

}  // namespace echosight::can
