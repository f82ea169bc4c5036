#pragma once
// RtdeRobotSim: a small RTDE server (protocol version 2) standing in for a UR controller on
// loopback, for tests and `echosight-ur-sim`. It plays a Simulation's trajectory:
// actual_TCP_pose = FlangeToBase(t) (the robot's TCP offset is zero) as x y z + rotation vector.
//
// Controller clock: `timestamp` is seconds since the first client's START, and equals the scan
// time of the trajectory (t > duration holds the last pose; the robot stands still). Package k
// is sent at origin + k / rate on CLOCK_MONOTONIC; after a stall or a reconnect the clock has
// run on and the packages in between are skipped, as a controller does.
// Rate: 125 Hz for a CB3 version (major 3), 500 Hz for e-Series (major 5), or the client's
// requested frequency if lower.
// Outputs it knows: timestamp, actual_TCP_pose, actual_q, target_q, actual_qd, actual_TCP_speed,
// speed_scaling (all doubles); any other name is answered "NOT_FOUND" (recipe id 0).
// Fault switches (any thread, take effect at the next package): disconnect the client, stall
// for a while, garbage bytes, an oversized packet, refuse protocol version 2, oversleep (this
// thread wakes late once, as a starved thread does: the late wake-up above, on demand).
//
// Contract: the constructor binds and listens (throws std::runtime_error), start() runs the
// server on its own thread, stop() / the destructor end it. One client at a time.
#include <atomic>
#include <cstdint>
#include <memory>
#include <string>
#include <thread>

#include "pipeline/runtime/clock.h"
#include "pipeline/sim/simulation.h"
#include "pipeline/sources/rtde/rtde_protocol.h"

namespace echosight {

struct RtdeRobotSimOptions {
  std::shared_ptr<const Simulation> sim;              // the trajectory played
  rtde::ControllerVersion version{3, 15, 8, 106339};  // CB3: 125 Hz
  std::string bind = "127.0.0.1";
  int port = 0;             // 0: any free port (see port())
  double catch_up_s = 1.0;  // a wake-up at most this late still sends every missed package
};

class RtdeRobotSim {
 public:
  explicit RtdeRobotSim(const RtdeRobotSimOptions& options);
  ~RtdeRobotSim();
  RtdeRobotSim(const RtdeRobotSim&) = delete;
  RtdeRobotSim& operator=(const RtdeRobotSim&) = delete;

  int port() const { return port_; }
  void start();
  void stop();

  // Fault switches.
  void disconnect_client() { fault_disconnect_.store(true); }
  void stall(double seconds) { stall_ns_.store(ns_from_seconds(seconds)); }
  void inject_garbage(int bytes) { garbage_bytes_.store(bytes); }
  void inject_oversized() { oversized_.store(true); }
  void refuse_protocol(bool refuse) { refuse_protocol_.store(refuse); }
  void oversleep(double seconds) { oversleep_ns_.store(ns_from_seconds(seconds)); }

  std::uint64_t packages_sent() const { return packages_sent_.load(); }
  std::uint64_t clients_accepted() const { return clients_.load(); }
  // Sent more than one period after their tick (this thread ran late), and the worst of them.
  std::uint64_t packages_late() const { return packages_late_.load(); }
  double worst_late_s() const { return seconds_from_ns(worst_late_ns_.load()); }
  // Ticks skipped because this thread ran more than catch_up_s late (not the stall() fault's).
  std::uint64_t ticks_skipped() const { return ticks_skipped_.load(); }
  bool streaming() const { return streaming_.load(); }
  double rate_hz() const;

 private:
  void run();
  void serve_requests();
  TimeNs tick_ns(std::uint64_t k) const;
  void send_package(TimeNs now);
  bool send_all(const std::uint8_t* p, std::size_t n);
  void close_client();

  RtdeRobotSimOptions opt_;
  int listen_fd_ = -1, client_ = -1, port_ = 0;
  std::thread thread_;
  std::atomic<bool> running_{false}, streaming_{false};
  std::atomic<bool> fault_disconnect_{false}, oversized_{false}, refuse_protocol_{false};
  std::atomic<TimeNs> stall_ns_{0}, oversleep_ns_{0};
  std::atomic<int> garbage_bytes_{0};
  std::atomic<std::uint64_t> packages_sent_{0}, clients_{0};
  std::atomic<std::uint64_t> packages_late_{0}, ticks_skipped_{0};
  std::atomic<TimeNs> worst_late_ns_{0};
  rtde::PacketReader reader_;
  // Recipe: per output, its kind and width in doubles.
  enum class Field : std::uint8_t { kTimestamp, kTcpPose, kQ, kZero6, kZero1 };
  Field fields_[64];
  int field_count_ = 0, values_per_package_ = 0;
  double rate_ = 125;
  TimeNs origin_ns_ = -1;  // controller time 0
  std::uint64_t next_tick_ = 0;
  TimeNs stall_until_ = 0;
  std::uint64_t garbage_seed_ = 0x9e3779b97f4a7c15ULL;
};

}  // namespace echosight
