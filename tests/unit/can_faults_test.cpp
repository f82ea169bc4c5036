// Every fault the bridge simulator can inject, each in its own short run of the simulated
// scan, through the host's decoding path (BridgeLink): the host counts exactly what was
// injected, and poses keep coming afterwards (survived). Plus a silence seen by the live
// source over a socketpair.
#include <gtest/gtest.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cerrno>
#include <cmath>
#include <cstring>
#include <map>
#include <thread>

#include "firmware_bridge/host/bridge_link.h"
#include "firmware_bridge/host/can_pose_source.h"
#include "firmware_bridge/simulator/bridge_sim.h"

using namespace echosight;
using namespace echosight::can;

namespace {

std::shared_ptr<const Simulation> sim() {
  static std::shared_ptr<const Simulation> s = [] {
    SimConfig c = quick_sim_config();
    c.noise = false;
    return Simulation::create(c);
  }();
  return s;
}

struct Outcome {
  std::map<std::string, std::uint64_t> counters;
  std::uint64_t injected = 0;
  std::uint64_t poses_after = 0;  // poses sampled 0.5 s or more after the fault ended
  std::uint64_t poses_sent = 0;
  int pulses = 0, misnumbered_pulses = 0;  // pulse k must be at frame time k
};

Outcome run_with(Fault f, std::int64_t arg, bool fd_pose = false) {
  BridgeSimOptions o;
  o.sim = sim();
  o.duration_s = 3.0;
  o.bridge.fd_pose = fd_pose;
  o.faults.push_back({1.0, f, arg});
  BridgeSim bs(o);
  BridgeLink link;
  BridgeSim::Emitted em[BridgeSim::kMaxPerStep];
  Outcome out;
  const double fault_end_s = 1.0 + ((f == Fault::kBusOff || f == Fault::kSilence) ? arg * 1e-6 : 0);
  std::uint64_t first_bridge_us = 0;
  bool have_first = false;
  int n;
  while ((n = bs.next(em)) >= 0) {
    for (int i = 0; i < n; ++i) {
      link.handle(em[i].frame, 1'000'000'000 + em[i].t_ns + 100'000);
      BridgeLink::Entry e;
      while (link.pop(&e)) {
        if (e.result != PoseSource::ReadResult::kPose) continue;
        if (!have_first) {
          first_bridge_us = e.bridge_us;
          have_first = true;
        }
        const double t =
            (static_cast<double>(e.bridge_us) - static_cast<double>(first_bridge_us)) * 1e-6;
        if (t > fault_end_s + 0.5) ++out.poses_after;
      }
    }
  }
  for (const auto& [k, v] : link.counters()) out.counters[k] = v;
  TimeNs t0 = 0;
  std::uint64_t c0 = 0;
  if (link.triggers()->first(&c0, &t0)) {
    for (std::uint64_t k = 0; k < 100; ++k) {
      TimeNs t;
      if (!link.triggers()->get(k, &t)) continue;
      ++out.pulses;
      const double expect_ns =
          static_cast<double>(sim()->frame_time_ns(k) - sim()->frame_time_ns(c0));
      if (std::fabs(static_cast<double>(t - t0) - expect_ns) > 1e6) ++out.misnumbered_pulses;
    }
  }
  out.injected = bs.core().injected(f);
  out.poses_sent = bs.core().poses_sent();
  return out;
}

}  // namespace

TEST(CanFaults, EachInjectedFaultIsCountedAndSurvived) {
  {
    Outcome o = run_with(Fault::kBadCrc, 5);
    EXPECT_EQ(o.injected, 5u);
    EXPECT_EQ(o.counters["rejected_bad_crc"], 5u);
    EXPECT_GT(o.poses_after, 100u);
  }
  {
    Outcome o = run_with(Fault::kRepeatCounter, 3);
    EXPECT_EQ(o.injected, 3u);
    EXPECT_EQ(o.counters["rejected_repeated_counter"], 3u);
    EXPECT_EQ(o.counters["counter_gaps"], 0u);
    EXPECT_GT(o.poses_after, 100u);
  }
  {
    Outcome o = run_with(Fault::kSkipCounter, 4);
    EXPECT_EQ(o.injected, 4u);
    EXPECT_EQ(o.counters["counter_gaps"], 4u);
    EXPECT_EQ(o.counters["frames_lost"], 4u);
    EXPECT_GT(o.poses_after, 100u);
  }
  {
    Outcome o = run_with(Fault::kShortDlc, 2);
    EXPECT_EQ(o.injected, 2u);
    EXPECT_EQ(o.counters["rejected_wrong_length"], 2u);
    EXPECT_GT(o.poses_after, 100u);
  }
  {
    Outcome o = run_with(Fault::kUnknownId, 6);
    EXPECT_EQ(o.injected, 6u);
    EXPECT_EQ(o.counters["rejected_unknown_id"], 6u);
    // Unknown frames do not disturb anything else.
    EXPECT_EQ(o.counters["poses"], o.poses_sent);
  }
  {
    Outcome o = run_with(Fault::kErrorFrame, 4);
    EXPECT_EQ(o.injected, 4u);
    EXPECT_EQ(o.counters["error_frames"], 4u);
    EXPECT_EQ(o.counters["error_warning"] + o.counters["error_passive"], 4u);
    EXPECT_EQ(o.counters["poses"], o.poses_sent);
  }
  {
    Outcome o = run_with(Fault::kBusOff, 300'000);
    EXPECT_EQ(o.injected, 1u);
    EXPECT_EQ(o.counters["bus_off"], 1u);
    EXPECT_EQ(o.counters["restarted"], 1u);
    EXPECT_GT(o.poses_after, 100u);
    // Pulses during the outage are lost, but the ones after keep their frame numbers.
    EXPECT_EQ(o.misnumbered_pulses, 0);
    EXPECT_NEAR(o.pulses, 91 - 9, 1);
    // 300 ms off the bus at 125 Hz: about 37 poses never sent.
    EXPECT_NEAR(static_cast<double>(o.poses_sent), 376.0 - 37.5, 2.0);
  }
  {
    Outcome o = run_with(Fault::kSilence, 400'000);
    EXPECT_EQ(o.injected, 1u);
    // One gap on each ID that sent meanwhile (pulses, time sync, the 4 pose parts, the
    // heartbeat due at 1.0 s); a 4-bit counter sees at most 14 of the frames each gap lost.
    EXPECT_EQ(o.counters["counter_gaps"], 7u);
    EXPECT_GE(o.counters["frames_lost"], 7u);
    EXPECT_LE(o.counters["frames_lost"], 7u * 14u);
    EXPECT_EQ(o.misnumbered_pulses, 0);
    EXPECT_GT(o.poses_after, 100u);
  }
  {
    Outcome o = run_with(Fault::kClockStep, -3'000'000);  // bridge clock 3 s back
    EXPECT_EQ(o.injected, 1u);
    EXPECT_GE(o.counters["clock_resets"], 1u);
    EXPECT_EQ(o.counters["clock_steps_back"], 1u);
    EXPECT_EQ(o.counters["rejected_stale"], 0u);
    EXPECT_EQ(o.counters["poses"], o.poses_sent);
  }
  {
    Outcome o = run_with(Fault::kBadCrc, 3, /*fd_pose=*/true);
    EXPECT_EQ(o.counters["rejected_bad_crc"], 3u);
    EXPECT_GE(o.counters["poses"], o.poses_sent - 3);
  }
}

TEST(CanFaults, ParsesScheduledFaultsAndRejectsBadOnes) {
  ScheduledFault f;
  std::string err;
  ASSERT_TRUE(parse_scheduled_fault("bus_off@4.5:300000", &f, &err)) << err;
  EXPECT_EQ(f.fault, Fault::kBusOff);
  EXPECT_DOUBLE_EQ(f.t_s, 4.5);
  EXPECT_EQ(f.arg, 300000);
  ASSERT_TRUE(parse_scheduled_fault("bad_crc@2", &f, &err));
  EXPECT_EQ(f.arg, 1);
  EXPECT_FALSE(parse_scheduled_fault("bad_crc", &f, &err));
  EXPECT_FALSE(parse_scheduled_fault("melt@2", &f, &err));
  EXPECT_NE(err.find("unknown fault"), std::string::npos);
  EXPECT_FALSE(parse_scheduled_fault("silence@x", &f, &err));
  EXPECT_FALSE(parse_scheduled_fault("silence@-1", &f, &err));
  EXPECT_FALSE(parse_scheduled_fault("@2", &f, &err));
  EXPECT_FALSE(parse_scheduled_fault("bad_crc@2:1.5", &f, &err)) << "a count is whole";
  EXPECT_NE(err.find("bad_crc@2:1.5"), std::string::npos) << err;
}

TEST(CanFaults, LiveSourceCountsSilenceAndEndsWhenThePeerCloses) {
  int sv[2];
  ASSERT_EQ(::socketpair(AF_UNIX, SOCK_SEQPACKET, 0, sv), 0);
  CanPoseOptions o;
  o.fd = sv[1];
  o.stall_timeout_s = 0.05;
  CanPoseSource src(o);
  ::close(sv[1]);
  PoseSample p;
  PoseReject why;
  std::uint64_t where;
  const TimeNs until = monotonic_ns() + 200'000'000;
  while (monotonic_ns() < until)
    EXPECT_EQ(src.read(&p, &why, &where), PoseSource::ReadResult::kRetry);
  std::uint64_t silences = 0;
  for (const auto& [k, v] : src.source_counters())
    if (k == "silences") silences = v;
  EXPECT_EQ(silences, 1u);
  ::close(sv[0]);
  EXPECT_EQ(src.read(&p, &why, &where), PoseSource::ReadResult::kEnd);
}
