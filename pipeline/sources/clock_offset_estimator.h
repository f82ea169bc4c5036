#pragma once
// ClockOffsetEstimator: maps a device clock (robot controller `timestamp`, bridge firmware tick)
// onto host CLOCK_MONOTONIC from pairs (device time of a sample, host time it was received).
//
// Model: host = device + offset(device), offset(d) = o_ref + drift * (d - d_ref). Every pair
// gives an upper bound of the offset (received = sent + transport delay, delay >= 0), so the
// estimate is the lower envelope: the minimum of (host - device) over a window of blocks, each
// block's minimum carried forward along the current drift. Late packets (scheduling, network
// queues, a reader that polled late) only raise single samples and never move the minimum;
// the drift (clock rate difference, ppm) is updated slowly from block minima a long baseline
// apart and clamped, so one bad block cannot bend the mapping.
// A device clock that jumps (controller restart: device time goes backwards, or the offset
// falls by more than reset_jump) restarts the estimate; resets() counts that.
//
// Contract: fixed-size state, no allocation, not thread-safe (one reader thread feeds and
// maps). to_host() before the first feed() returns false.
#include <cstdint>

#include "pipeline/runtime/clock.h"

namespace echosight {

class ClockOffsetEstimator {
 public:
  struct Params {
    int block_samples = 64;       // samples per block (0.5 s at 125 Hz)
    double max_drift_ppm = 500;   // |drift| is clamped to this
    double drift_gain = 0.3;      // weight of a new drift measurement (the first is taken whole)
    double min_baseline_s = 4.0;  // block minima at least this far apart measure drift
    double reset_jump_s = 0.5;    // offset falling by more than this = a new device clock
  };
  static constexpr int kBlocks = 16;  // window = kBlocks * block_samples samples

  ClockOffsetEstimator() : ClockOffsetEstimator(Params{}) {}
  explicit ClockOffsetEstimator(const Params& p) : p_(p) {}

  void reset() noexcept;
  // One pair: device time of the sample, host CLOCK_MONOTONIC when it was received.
  void feed(TimeNs device_ns, TimeNs host_ns) noexcept;
  // Host time of a device time; false before the first feed.
  bool to_host(TimeNs device_ns, TimeNs* host_ns) const noexcept;

  bool valid() const noexcept { return samples_ > 0; }
  std::uint64_t samples() const noexcept { return samples_; }
  std::uint64_t resets() const noexcept { return resets_; }
  double drift_ppm() const noexcept { return drift_ * 1e6; }
  // Current estimate of (host - device) at device time d, ns.
  double offset_ns(TimeNs device_ns) const noexcept;

 private:
  struct Block {
    TimeNs device_ns = 0;  // device time of the block's minimum
    double offset_ns = 0;  // its (host - device)
  };
  void close_block() noexcept;

  Params p_;
  Block blocks_[kBlocks];
  int block_count_ = 0, block_head_ = 0;  // ring of closed blocks, oldest at head
  Block current_;
  int current_n_ = 0;
  double drift_ = 0;  // d(offset)/d(device)
  bool have_drift_ = false, have_drift_ref_ = false;
  Block drift_ref_;
  TimeNs last_device_ = 0;
  std::uint64_t samples_ = 0, resets_ = 0;
};

}  // namespace echosight
