#pragma once
// BridgeSim: the bridge firmware core (core/bridge_core.h) driven by the simulator's scan with
// the hardware's timing: pose k enters at Simulation::pose_time_ns(k) (125 or 500 Hz,
// sim.pose_rate_hz), a frame-sync edge at frame_time_ns(k) (the video rate), and the main loop
// ticks every tick_us between them. Poses are SimPoseSource::sample(k) (FlangeToBase, the
// simulator's noise included when it is on).
//
// Clocks: scan time t (ns from the first pose) is the true time. The bridge's timer reads
// boot_us + t * (1 + drift_ppm 1e-6) microseconds; FrameSync / PoseTime / TimeSync carry that.
// Faults are armed at their scan time (core/bridge_core.h, Fault).
//
// Runners: write_candump() writes the whole run as a candump log at once (no CAN interface, no
// waiting), each frame stamped epoch + t + latency (+ uniform jitter); play_fd() sends the
// frames over an open socket (a raw CAN socket, or an AF_UNIX SOCK_SEQPACKET socketpair: one
// struct can_frame / canfd_frame per packet) at their real times, reading host commands back.
//
// Contract: built on the main thread (allocates its fault list); advance() does not allocate.
#include <atomic>
#include <cstdint>
#include <cstdio>
#include <memory>
#include <vector>

#include "firmware_bridge/core/bridge_core.h"
#include "pipeline/runtime/clock.h"
#include "pipeline/sim/sim_sources.h"
#include "pipeline/sim/simulation.h"

namespace echosight::can {

struct ScheduledFault {
  double t_s = 0;  // scan time
  Fault fault = Fault::kBadCrc;
  std::int64_t arg = 1;
};

struct BridgeSimOptions {
  std::shared_ptr<const Simulation> sim;
  BridgeConfig bridge;
  double drift_ppm = 0;               // bridge timer rate error
  std::uint64_t boot_us = 5'000'000;  // bridge timer at scan time 0 (bridge up for 5 s)
  double duration_s = 0;              // 0: until the last pose, plus 0.2 s
  double tick_us = 1000;              // main loop period between inputs
  std::vector<ScheduledFault> faults;
};

// "NAME@T[:ARG]" (e.g. "bad_crc@2.5:10", "bus_off@4:300000") -> a fault. False when malformed.
bool parse_scheduled_fault(const std::string& s, ScheduledFault* out, std::string* error);

class BridgeSim {
 public:
  struct Emitted {
    CanFrame frame;
    TimeNs t_ns = 0;  // scan time of transmission
  };
  static constexpr int kMaxPerStep = BridgeCore::kMaxOut;

  explicit BridgeSim(const BridgeSimOptions& options);

  // Runs the core's next step; *out gets its frames (up to kMaxPerStep), returns the count.
  // Returns -1 once the run is over.
  int next(Emitted* out) noexcept;
  TimeNs next_time_ns() const noexcept { return next_ns_; }
  TimeNs end_ns() const noexcept { return end_ns_; }
  void receive(const CanFrame& host_frame) noexcept;  // a frame from the host, for the next step

  const BridgeCore& core() const { return core_; }
  std::uint64_t bridge_timer_us(TimeNs t_ns) const noexcept;

 private:
  BridgeSimOptions opt_;
  SimPoseSource poses_;
  BridgeCore core_;
  std::uint64_t next_pose_ = 0, next_frame_ = 0;
  std::size_t next_fault_ = 0;
  TimeNs next_tick_ = 0, next_ns_ = 0, end_ns_ = 0;
  CanFrame rx_[8];
  int rx_n_ = 0;
};

struct CandumpWriteOptions {
  TimeNs epoch_ns = 0;  // wall-clock stamp of scan time 0
  double latency_us =
      150;  // transmit to the recorder's receive stamp (one 8-byte frame ~ 0.1 ms at 1 Mbit/s)
  double jitter_us = 0;  // uniform extra receive delay
  std::uint64_t seed = 1;
  const char* iface = "can0";
};
// Returns the number of frames written.
std::uint64_t write_candump(BridgeSim* sim, std::FILE* out, const CandumpWriteOptions& o);

// Sends over fd until the run ends or *stop; paced on CLOCK_MONOTONIC from start_ns (scan
// time 0). Returns the number of frames sent; stops early (returns what it sent) when the
// peer goes away.
std::uint64_t play_fd(BridgeSim* sim, int fd, TimeNs start_ns, const std::atomic<bool>* stop);

}  // namespace echosight::can
