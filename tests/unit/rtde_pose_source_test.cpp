// RtdePoseSource against the RTDE robot simulator on loopback: handshake and recipe, clear
// errors (unknown field, refused protocol, nobody listening), poses equal to the trajectory,
// and the faults: garbage, oversized packets, a disconnect and a stall, after each of which
// the stream goes on.
#include "pipeline/sources/rtde/rtde_pose_source.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <thread>
#include <vector>

#include "pipeline/apps/source_factory.h"
#include "pipeline/config/config.h"
#include "pipeline/sim/rtde_robot_sim.h"
#include "pipeline/sim/simulation.h"

using namespace echosight;

namespace {

std::shared_ptr<const Simulation> test_sim() {
  Config c = load_config("").config;
  c.sim = quick_sim_config();
  c.sim.noise = false;
  return Simulation::create(sim_config_for(c));
}

RtdeRobotSimOptions opts(std::shared_ptr<const Simulation> sim) {
  RtdeRobotSimOptions o;
  o.sim = std::move(sim);
  return o;
}

RtdeOptions client_for(const RtdeRobotSim& robot) {
  RtdeOptions o;
  o.port = robot.port();
  o.connect_timeout_s = 1.0;
  o.reconnect_min_s = 0.05;
  o.reconnect_max_s = 0.2;
  return o;
}

struct Got {
  std::vector<PoseSample> poses;
  int rejected = 0;
  std::vector<std::uint64_t> where;
};

// Reads until n poses arrived or the time is up.
Got read_for(RtdePoseSource& s, std::size_t n, double seconds) {
  Got g;
  const TimeNs end = monotonic_ns() + ns_from_seconds(seconds);
  while (g.poses.size() < n && monotonic_ns() < end) {
    PoseSample p;
    PoseReject why = PoseReject::kNone;
    std::uint64_t where = 0;
    const auto r = s.read(&p, &why, &where);
    if (r == PoseSource::ReadResult::kPose) g.poses.push_back(p);
    if (r == PoseSource::ReadResult::kRejected) {
      EXPECT_EQ(why, PoseReject::kMalformed);
      ++g.rejected;
      g.where.push_back(where);
    }
    if (r == PoseSource::ReadResult::kRetry)
      std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  return g;
}

}  // namespace

TEST(RtdePoseSource, HandshakeRecipeAndPosesEqualTheTrajectory) {
  auto sim = test_sim();
  RtdeRobotSim robot(opts(sim));
  robot.start();
  RtdePoseSource src(client_for(robot));
  src.connect();
  EXPECT_EQ(src.controller_version().major, 3u);
  EXPECT_EQ(src.frequency_hz(), 125.0);
  EXPECT_TRUE(src.is_live());
  const Got g = read_for(src, 200, 5.0);
  ASSERT_EQ(g.poses.size(), 200u);
  EXPECT_EQ(g.rejected, 0);
  TimeNs zero = 0;
  ASSERT_TRUE(src.controller_to_host_ns(0.0, &zero));
  double worst_pos = 0, worst_rot = 0;
  // Controller tick of each pose, walking back from the last one, whose tick is read from the
  // final mapping (it was mapped with the settled estimate): the tick before is as many periods
  // back as the two mapped times are apart (one a package; more only where the robot skipped
  // ticks, starved). Reading each pose's tick from its own mapped time instead would name the
  // wrong tick for a pose mapped half a period late: the estimator's offset is the lower
  // envelope of (receive - controller) time, so it only falls as faster packets arrive, and if
  // this process ran late for the first packets, the first poses are mapped late by as much.
  const std::size_t n = g.poses.size();
  std::vector<long long> tick(n);
  tick[n - 1] = std::llround(static_cast<double>(g.poses[n - 1].t_sample_ns - zero) / 8e6);
  for (std::size_t i = n - 1; i > 0; --i)
    tick[i - 1] =
        tick[i] -
        std::max<long long>(
            1, std::llround(
                   static_cast<double>(g.poses[i].t_sample_ns - g.poses[i - 1].t_sample_ns) / 8e6));
  double latest_ms = 0;
  for (std::size_t i = 0; i < n; ++i) {
    const PoseSample& p = g.poses[i];
    EXPECT_EQ(p.seq, i);
    if (i) {
      EXPECT_GT(p.t_sample_ns, g.poses[i - 1].t_sample_ns);
    }
    const long long k = tick[i];
    // Never mapped earlier than the final mapping puts its tick (the envelope only falls); how
    // much later depends on how late this process ran, so it is printed, not bounded. The
    // estimator's accuracy is held on synthetic delays (RtdeClockOffset.*, CanClock.*).
    const double late_ms = static_cast<double>(p.t_sample_ns - zero - k * 8'000'000) * 1e-6;
    EXPECT_GT(late_ms, -0.05 * 8) << i << ": mapped earlier than the final mapping";
    latest_ms = std::max(latest_ms, late_ms);
    const Eigen::Isometry3d truth =
        sim->trajectory().flange_to_base(static_cast<double>(k) * 0.008);
    worst_pos = std::max(worst_pos, (truth.translation() - Eigen::Vector3d(p.position_m)).norm());
    const Eigen::Quaterniond q(p.orientation_xyzw[3], p.orientation_xyzw[0], p.orientation_xyzw[1],
                               p.orientation_xyzw[2]);
    worst_rot = std::max(worst_rot, q.angularDistance(Eigen::Quaterniond(truth.linear())));
  }
  EXPECT_LT(worst_pos, 1e-12);
  EXPECT_LT(worst_rot, 1e-9);
  EXPECT_EQ(src.counters().malformed.load(), 0u);
  EXPECT_EQ(src.counters().drops.load(), 0u);
  // Received more than late_s after the mapped sample time: a figure of the machine's
  // scheduling on loopback, printed, not bounded.
  std::printf(
      "[ rtde ] 200 poses, worst position error %.3g m, rotation %.3g rad, drift %.1f ppm; "
      "mapped at most %.3f ms after the final mapping; %llu received late, %llu ticks skipped\n",
      worst_pos, worst_rot, src.clock().drift_ppm(), latest_ms,
      static_cast<unsigned long long>(src.counters().late.load()),
      static_cast<unsigned long long>(src.counters().skipped.load()));
}

TEST(RtdePoseSource, ESeriesStreamsAt500Hz) {
  RtdeRobotSimOptions o = opts(test_sim());
  o.version = {5, 11, 0, 0};
  RtdeRobotSim robot(o);
  robot.start();
  RtdePoseSource src(client_for(robot));
  src.connect();
  EXPECT_EQ(src.frequency_hz(), 500.0);
  const Got g = read_for(src, 250, 3.0);
  ASSERT_EQ(g.poses.size(), 250u);
  // The median sample interval: the mapped times follow the controller's 2 ms steps, except
  // where the clock estimate moves (a block with a lower minimum delay; on a loaded machine the
  // first blocks' delays are high), which shifts one interval, not the median.
  std::vector<double> dts;
  for (std::size_t i = 1; i < g.poses.size(); ++i)
    dts.push_back(static_cast<double>(g.poses[i].t_sample_ns - g.poses[i - 1].t_sample_ns));
  std::nth_element(dts.begin(), dts.begin() + dts.size() / 2, dts.end());
  EXPECT_NEAR(dts[dts.size() / 2], 2e6, 2e3);
}

TEST(RtdePoseSource, UnknownRecipeFieldIsAClearError) {
  RtdeRobotSim robot(opts(test_sim()));
  robot.start();
  RtdeOptions o = client_for(robot);
  o.extra_outputs = "actual_TCP_speed,no_such_variable";
  RtdePoseSource src(o);
  try {
    src.connect();
    FAIL() << "connect() accepted an unknown field";
  } catch (const std::runtime_error& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("no_such_variable"), std::string::npos) << m;
    EXPECT_NE(m.find("NOT_FOUND"), std::string::npos) << m;
    EXPECT_EQ(m.find("actual_TCP_speed"), std::string::npos) << m;  // that one is known
  }
}

TEST(RtdePoseSource, RefusedProtocolVersionAndNobodyListeningAreClearErrors) {
  RtdeRobotSim robot(opts(test_sim()));
  robot.refuse_protocol(true);
  robot.start();
  {
    RtdePoseSource src(client_for(robot));
    try {
      src.connect();
      FAIL();
    } catch (const std::runtime_error& e) {
      EXPECT_NE(std::string(e.what()).find("protocol version 2"), std::string::npos) << e.what();
    }
  }
  RtdeOptions o = client_for(robot);
  robot.stop();
  {
    RtdeRobotSim probe(opts(test_sim()));
    o.port = probe.port();
  }  // a port that was free: closed now
  RtdePoseSource src(o);
  try {
    src.connect();
    FAIL();
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("connect"), std::string::npos) << e.what();
  }
}

TEST(RtdePoseSource, GarbageAndOversizedPacketsAreRejectedAndTheStreamGoesOn) {
  RtdeRobotSim robot(opts(test_sim()));
  robot.start();
  RtdePoseSource src(client_for(robot));
  src.connect();
  ASSERT_EQ(read_for(src, 20, 2.0).poses.size(), 20u);
  robot.inject_oversized();
  Got a = read_for(src, 30, 2.0);
  EXPECT_EQ(a.poses.size(), 30u);
  EXPECT_EQ(src.counters().oversized.load(), 1u);
  ASSERT_EQ(a.rejected, 1);
  EXPECT_GT(a.where[0], 20u);  // the packet number of the oversized one
  for (int round = 0; round < 5; ++round) {
    robot.inject_garbage(64 + 50 * round);
    Got b = read_for(src, 30, 2.0);
    EXPECT_EQ(b.poses.size(), 30u) << round;
    EXPECT_GE(b.rejected, 1) << round;
  }
  EXPECT_GE(src.counters().malformed.load(), 5u);
  EXPECT_EQ(src.counters().drops.load(), 0u);
}

TEST(RtdePoseSource, ReconnectsAfterDisconnectAndStallAndCountsTheGap) {
  RtdeRobotSim robot(opts(test_sim()));
  robot.start();
  RtdeOptions o = client_for(robot);
  o.stall_timeout_s = 0.25;
  RtdePoseSource src(o);
  src.connect();
  const Got before = read_for(src, 25, 2.0);
  ASSERT_EQ(before.poses.size(), 25u);
  robot.disconnect_client();
  const Got after = read_for(src, 50, 3.0);
  ASSERT_EQ(after.poses.size(), 50u);
  EXPECT_EQ(src.counters().drops.load(), 1u);
  EXPECT_EQ(src.counters().connects.load(), 2u);
  EXPECT_GT(src.counters().skipped.load(), 0u);  // the controller clock ran on meanwhile
  EXPECT_GT(after.poses.front().t_sample_ns, before.poses.back().t_sample_ns);
  EXPECT_EQ(robot.clients_accepted(), 2u);

  robot.stall(0.6);
  const Got stalled = read_for(src, 50, 4.0);
  ASSERT_EQ(stalled.poses.size(), 50u);
  EXPECT_GE(src.counters().drops.load(), 2u);
  const std::uint64_t skipped = src.counters().skipped.load();
  EXPECT_GT(skipped, 60u) << "0.6 s at 125 Hz is ~75 packages";
  std::printf("[ rtde ] drops %llu, connects %llu, skipped %llu, last error: %s\n",
              static_cast<unsigned long long>(src.counters().drops.load()),
              static_cast<unsigned long long>(src.counters().connects.load()),
              static_cast<unsigned long long>(skipped), src.last_error().c_str());
}

// A robot simulator thread that wakes late (a loaded host) still sends every package, late and
// in order, as a real controller's packages would reach a loaded host; only one more than
// catch_up_s (1 s) behind skips ahead. Lower bounds only: load makes the thread later still.
TEST(RtdePoseSource, ARobotThreadWakingLateSendsEveryPackageLate) {
  RtdeRobotSim robot(opts(test_sim()));
  robot.start();
  RtdeOptions o = client_for(robot);
  o.stall_timeout_s = 5;  // the 1.5 s oversleep below is not a lost controller
  RtdePoseSource src(o);
  src.connect();
  ASSERT_EQ(read_for(src, 20, 2.0).poses.size(), 20u);
  const std::uint64_t skipped0 = src.counters().skipped.load();
  const std::uint64_t late0 = robot.packages_late();
  robot.oversleep(0.3);
  const Got caught_up = read_for(src, 80, 4.0);
  ASSERT_EQ(caught_up.poses.size(), 80u);
  EXPECT_EQ(src.counters().skipped.load(), skipped0) << "a package went missing";
  for (std::size_t i = 1; i < caught_up.poses.size(); ++i)
    ASSERT_EQ(caught_up.poses[i].seq, caught_up.poses[i - 1].seq + 1) << i;
  EXPECT_GE(robot.packages_late() - late0, 30u) << "0.3 s at 125 Hz is ~37 packages late";
  EXPECT_GE(robot.worst_late_s(), 0.29);
  EXPECT_EQ(robot.ticks_skipped(), 0u);

  robot.oversleep(1.5);
  ASSERT_EQ(read_for(src, 40, 4.0).poses.size(), 40u);
  // Past catch_up_s it skips to the tick that is due: 1.5 s at 125 Hz is ~187 ticks.
  EXPECT_GE(robot.ticks_skipped(), 180u);
  EXPECT_GE(src.counters().skipped.load() - skipped0, robot.ticks_skipped());
  EXPECT_EQ(src.counters().drops.load(), 0u);
  std::printf("[ rtde ] robot: %llu packages late (worst %.0f ms), %llu ticks skipped\n",
              static_cast<unsigned long long>(robot.packages_late()), robot.worst_late_s() * 1e3,
              static_cast<unsigned long long>(robot.ticks_skipped()));
}

TEST(RtdeAddress, ParsesUrlsAndRejectsBadOnes) {
  std::string host, err;
  int port = 0;
  ASSERT_TRUE(parse_rtde_address("rtde://192.168.1.10", &host, &port, &err));
  EXPECT_EQ(host, "192.168.1.10");
  EXPECT_EQ(port, 30004);
  ASSERT_TRUE(parse_rtde_address("rtde://ur5.local:30005", &host, &port, &err));
  EXPECT_EQ(host, "ur5.local");
  EXPECT_EQ(port, 30005);
  EXPECT_FALSE(parse_rtde_address("rtde://robot:99999", &host, &port, &err));
  EXPECT_FALSE(parse_rtde_address("rtde://", &host, &port, &err));
  EXPECT_FALSE(parse_rtde_address("http://robot", &host, &port, &err));
  EXPECT_FALSE(parse_rtde_address("rtde://robot:x", &host, &port, &err));
}
