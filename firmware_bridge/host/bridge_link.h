#pragma once
// BridgeLink: what both CAN pose sources (live socket, candump log) do with each received frame:
// decode and validate it (CanDecoder), feed the bridge-clock estimator (TimeSync at transmit,
// FrameSync pulse times and pose sample times, each paired with the receive stamp of the frame
// that left the bridge at that time: ClockOffsetEstimator's lower envelope
// takes the transport delay out and ignores late frames), map sample times and frame-sync
// pulses onto the host clock, record pulses in the TriggerTable, and queue what the pose
// reader must see: poses, and rejections of pose frames (as PoseReject). Rejections of any
// frame are counted by reason in the decoder's stats; counters() lists everything.
// The mapping handed on never steps back: the estimate falls when a frame comes through
// faster than all before it, and if the first frames were all read late (a reader starved at
// start-up) it falls by as much as they were late (about 80 ms beside three busy loops,
// 2026-12-25). Stepping back would put later poses before earlier ones (refused as
// out_of_order) and frame pulses before the previous frame's (bad_timestamp). Instead the
// mapped times run at half the bridge clock's rate until they meet the estimate again (80 ms
// in 0.16 s of bridge time: quickly, because until then a live capture's frames arrive before
// their pulses' mapped times); poses and pulses go through the same mapping, in the order
// they came, so a frame and the poses around it still agree. Entries mapped more than 0.1 ms
// after the estimate are counted (`clock_slewed`).
//
// Contract: one thread calls handle() / pop(); counters() from any thread. Fixed-size state.
#include <cstdint>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "firmware_bridge/host/can_decoder.h"
#include "firmware_bridge/host/trigger_table.h"
#include "pipeline/messages/pose_sample.h"
#include "pipeline/sources/clock_offset_estimator.h"
#include "pipeline/sources/pose_source.h"

namespace echosight::can {

class BridgeLink {
 public:
  struct Entry {
    bool trigger = false;  // a frame-sync pulse (pose: bridge_us = pulse time, seq = counter)
    PoseSource::ReadResult result = PoseSource::ReadResult::kPose;
    PoseSample pose;  // t_sample_ns on the receive clock
    PoseReject why = PoseReject::kNone;
    std::uint64_t where = 0;  // frame number
    std::uint64_t bridge_us = 0;
  };
  static constexpr int kQueue = 256;

  explicit BridgeLink(const ClockOffsetEstimator::Params& clock = {});

  // One received frame with its receive stamp (host CLOCK_MONOTONIC, or the log's clock).
  void handle(const CanFrame& f, TimeNs rx_ns) noexcept;
  // Oldest queued pose or rejection (sample time mapped with the current clock estimate);
  // false if none. Pulses queued before it are mapped the same way and put into the trigger
  // table on the way: both are mapped with the estimate of the moment they are handed on, so
  // a frame and the poses around it agree even while the estimate is still settling.
  bool pop(Entry* out) noexcept;
  int queued() const noexcept { return count_; }

  const CanDecoder& decoder() const { return decoder_; }
  const ClockOffsetEstimator& clock() const { return clock_; }
  std::shared_ptr<TriggerTable> triggers() const { return triggers_; }
  std::uint64_t bus_off_now() const { return bus_off_.load(std::memory_order_relaxed); }
  // Every counter, named, for PoseSource::source_counters().
  std::vector<std::pair<std::string, std::uint64_t>> counters() const;
  std::uint64_t queue_overflows() const { return overflows_.load(std::memory_order_relaxed); }

 private:
  void push(const Entry& e) noexcept;
  // The host time handed on for bridge time bridge_ns, given the estimate's (see the top).
  TimeNs monotone(TimeNs bridge_ns, TimeNs estimate_ns) noexcept;
  static constexpr double kSlewFraction = 0.5;  // the rate given up while catching up
  static constexpr TimeNs kSlewCounted = 100'000;

  CanDecoder decoder_;
  ClockOffsetEstimator clock_;
  std::shared_ptr<TriggerTable> triggers_;
  Entry queue_[kQueue];
  int head_ = 0, count_ = 0;
  std::uint64_t frame_no_ = 0;
  TimeNs pose_rx_ns_ = 0;     // receive stamp of the current classic pose's PoseTime
  bool have_mapped_ = false;  // the last entry mapped, under the estimate of mapped_resets_
  TimeNs last_bridge_ns_ = 0, last_host_ns_ = 0;
  std::uint64_t mapped_resets_ = 0;
  std::atomic<std::uint64_t> slewed_{0};
  std::atomic<std::uint64_t> overflows_{0}, clock_resets_{0}, bus_off_{0};
};

}  // namespace echosight::can
