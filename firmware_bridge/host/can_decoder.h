#pragma once
// CanDecoder: the host's view of the bridge's frames. Decodes each frame by the protocol table
// (core/protocol.h, checked against the DBC), validates it (identifier, length, E2E CRC and
// counter, value ranges, classic pose assembly by PoseSeq, stale and duplicate sample times),
// widens the bridge's truncated clock fields to 64-bit microseconds, and counts every rejection
// by reason. Error frames are classified (bus-off, restarted, error passive / warning).
//
// Contract: no OS calls, no allocation, no exceptions; one thread decodes. The counters are
// atomics so the main thread may read them at any time (source_counters()).
#include <atomic>
#include <cstdint>

#include "firmware_bridge/core/can_frame.h"
#include "firmware_bridge/core/e2e.h"
#include "firmware_bridge/core/protocol.h"

namespace echosight::can {

enum class CanReject : std::uint8_t {
  kNone = 0,
  kUnknownId,        // identifier not in the DBC (or a 29-bit one)
  kRemoteFrame,      // RTR: the bridge never sends them
  kWrongLength,      // DLC differs from the DBC's (short frame) or classic/FD mismatch
  kBadCrc,           // E2E CRC-8 does not match
  kBadCounter,       // counter value 15 (never sent)
  kRepeatedCounter,  // same E2E counter as the previous frame of this ID
  kIncompletePose,   // classic pose parts missing or with another PoseSeq
  kOutOfRange,       // a signal outside its DBC [min|max], or kept components too large
  kStale,            // sample time older than the last accepted pose
  kDuplicate,        // same sample time as the last accepted pose
  kCount
};
const char* can_reject_name(CanReject r) noexcept;

struct DecodedEvent {
  enum class Kind : std::uint8_t {
    kNothing,
    kPose,
    kFrameSync,
    kTimeSync,
    kHeartbeat,
    kBusError,
    kRejected
  };
  Kind kind = Kind::kNothing;
  CanReject reject = CanReject::kNone;
  bool pose_frame = false;                        // the frame was (or claimed to be) part of a pose
  PoseReading pose;                               // kPose: sample_us widened to 64 bits
  std::uint64_t pose_seq = 0;                     // kPose: running pose number (widened PoseSeq)
  std::uint64_t frame_counter = 0, pulse_us = 0;  // kFrameSync (widened)
  std::uint64_t bridge_us = 0;                    // kTimeSync
  BridgeState state = BridgeState::kBoot;         // kHeartbeat
  std::uint32_t error_class = 0;                  // kBusError: err::k* bits
  std::uint8_t error_detail = 0;                  // kBusError: data[1] (controller)
};

class CanDecoder {
 public:
  struct Stats {
    std::atomic<std::uint64_t> frames{0}, poses{0}, frame_syncs{0}, time_syncs{0}, heartbeats{0};
    std::atomic<std::uint64_t> counter_gaps{0},
        frames_lost{0};  // E2E counter jumps, frames missing
    std::atomic<std::uint64_t> error_frames{0}, bus_off{0}, restarted{0}, error_passive{0},
        error_warning{0}, controller_overflow{0}, clock_steps_back{0};
    std::atomic<std::uint64_t> rejects[static_cast<int>(CanReject::kCount)] = {};
    std::atomic<std::uint64_t> bridge_state{0}, bridge_tx_errors{0}, bridge_rx_errors{0};
  };

  // A pose this much older than the last one means the bridge clock stepped back.
  static constexpr std::uint64_t kClockStepUs = 100'000;
  // How far |q|^2 of a decoded orientation may be from 1 (out_of_range beyond).
  static constexpr double kUnitNormTolerance = 1e-4;

  DecodedEvent decode(const CanFrame& f) noexcept;
  // Drops a half-assembled classic pose (after bus-off: its other parts are gone).
  void reset_assembly() noexcept {
    have_time_ = false;
    parts_ = 0;
  }
  const Stats& stats() const noexcept { return stats_; }

 private:
  DecodedEvent reject(DecodedEvent e, CanReject r) noexcept;
  std::uint64_t widen(std::uint64_t raw, int bits) noexcept;  // against last_bridge_us_
  DecodedEvent finish_pose(DecodedEvent e) noexcept;

  Stats stats_;
  E2eChecker checkers_[16];
  // Classic pose assembly.
  bool have_time_ = false;
  std::uint8_t seq_ = 0, parts_ = 0;
  PoseReading partial_;
  std::uint8_t largest_ = 3;
  double kept_[3] = {0, 0, 0};
  // Widening state.
  bool have_bridge_time_ = false;
  std::uint64_t last_bridge_us_ = 0;
  bool have_frame_counter_ = false;
  std::uint64_t last_frame_counter_ = 0;
  std::uint64_t pose_count_ = 0;
  bool have_last_pose_ = false;
  std::uint64_t last_pose_us_ = 0;
};

}  // namespace echosight::can
