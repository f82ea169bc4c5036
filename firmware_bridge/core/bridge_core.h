#pragma once
// BridgeCore: the bridge firmware's portable core. The MCU's main loop calls step() with its
// free-running microsecond timer and what happened since the last call (a new pose sample from
// the robot / encoder interface, a frame-sync edge from the scanner's video output, frames
// received from the host); step() returns the frames to transmit, in order.
//
// What it sends (firmware_bridge/echosight_bridge.dbc): a pose per input sample (4 classic frames
// tied by PoseSeq, or one CAN FD PoseFd frame), a FrameSync per sync edge (FrameCounter counts
// edges since start), TimeSync every time_sync_period_us (bridge clock at transmit), Heartbeat
// every heartbeat_period_us. Every frame is E2E protected (core/e2e.h) with its own counter.
// Host commands: Start (stream poses and sync pulses), Stop (heartbeat and time sync only),
// Marker (counted), SetPoseRate (reported in pose_rate_hz() for the sampling loop).
//
// Fault injection (tests, bridge simulator, HIL soak): inject() arms a fault that the next
// step()s apply; injected() counts what was actually applied, so a test can check the host
// counted every one. Error frames and bus-off are produced as the host's kernel would report
// them (error-class frames); bus-off also silences transmission until the restart.
//
// Contract: portable C++ (no OS calls, no heap, no exceptions), fixed-size state; not
// thread-safe (one main loop).
#include <cstdint>

#include "firmware_bridge/core/can_frame.h"
#include "firmware_bridge/core/e2e.h"
#include "firmware_bridge/core/protocol.h"

namespace echosight::can {

struct BridgeConfig {
  int pose_rate_hz = 125;  // 125 or 500 (reported; the sampling loop honours it)
  bool fd_pose = false;    // CAN FD PoseFd instead of 4 classic frames
  std::uint32_t time_sync_period_us = 100'000;
  std::uint32_t heartbeat_period_us = 1'000'000;
  bool auto_start = true;  // stream from boot without waiting for Start
};

struct BridgeInputs {
  const PoseReading* pose = nullptr;  // a new sample (sample_us on the bridge clock, unstepped)
  bool sync_pulse = false;            // a frame-sync edge at this step's time
  const CanFrame* rx = nullptr;       // frames received from the host
  int rx_count = 0;
};

enum class Fault : std::uint8_t {
  kBadCrc,         // arg: frames sent with a wrong CRC
  kRepeatCounter,  // arg: frames sent with the previous counter of their ID
  kSkipCounter,    // arg: frames whose counter jumps by 2
  kShortDlc,       // arg: frames cut 3 bytes short
  kUnknownId,      // arg: frames with an identifier not in the DBC (0x555)
  kErrorFrame,     // arg: controller error frames (error warning / passive)
  kBusOff,         // arg: microseconds off the bus, then "controller restarted"
  kClockStep,      // arg: microseconds added to the bridge clock (may be negative)
  kSilence,        // arg: microseconds with nothing sent (cable pulled)
  kCount
};
const char* fault_name(Fault f) noexcept;
// Parses a fault_name(); false when unknown.
bool parse_fault(const char* name, Fault* out) noexcept;

class BridgeCore {
 public:
  static constexpr int kMaxOut = 24;  // most frames one step() can return

  explicit BridgeCore(const BridgeConfig& config) noexcept;

  // Returns the number of frames written to out (at most cap, and at most kMaxOut).
  int step(std::uint64_t now_us, const BridgeInputs& in, CanFrame* out, int cap) noexcept;
  void inject(Fault f, std::int64_t arg) noexcept;

  std::uint64_t injected(Fault f) const noexcept { return applied_[static_cast<int>(f)]; }
  BridgeState state() const noexcept { return state_; }
  int pose_rate_hz() const noexcept { return cfg_.pose_rate_hz; }
  std::uint64_t markers() const noexcept { return markers_; }
  std::uint64_t commands_rejected() const noexcept { return commands_rejected_; }
  std::uint64_t poses_sent() const noexcept { return poses_sent_; }
  // The bridge clock: the timer plus any injected steps.
  std::uint64_t bridge_time_us(std::uint64_t now_us) const noexcept {
    return static_cast<std::uint64_t>(static_cast<std::int64_t>(now_us) + clock_step_us_);
  }

 private:
  void handle_rx(const CanFrame& f) noexcept;
  bool emit(const MessageDef& m, CanFrame* f, CanFrame* out, int* n, int cap) noexcept;
  void emit_raw(const CanFrame& f, CanFrame* out, int* n, int cap) noexcept;
  void encode_pose(const PoseReading& p, CanFrame* out, int* n, int cap) noexcept;

  BridgeConfig cfg_;
  BridgeState state_ = BridgeState::kBoot;
  std::uint8_t counters_[16] = {};  // per message-table index
  std::uint8_t pose_seq_ = 0;
  std::uint8_t sync_seq_ = 0;
  std::uint32_t frame_counter_ = 0;
  bool started_clock_ = false;
  std::uint64_t next_time_sync_us_ = 0, next_heartbeat_us_ = 0, boot_us_ = 0;
  std::int64_t clock_step_us_ = 0;
  std::int64_t pending_[static_cast<int>(Fault::kCount)] = {};
  std::uint64_t applied_[static_cast<int>(Fault::kCount)] = {};
  std::uint64_t silent_until_us_ = 0, bus_off_until_us_ = 0;
  bool bus_off_ = false;
  std::uint8_t tx_errors_ = 0, rx_errors_ = 0;
  std::uint64_t markers_ = 0, commands_rejected_ = 0, poses_sent_ = 0;
  std::uint64_t now_ = 0;
  E2eChecker host_cmd_check_;
};

}  // namespace echosight::can
