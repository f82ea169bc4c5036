// Bridge clock -> CLOCK_MONOTONIC through the host's real path (BridgeCore frames, BridgeLink:
// decoder + ClockOffsetEstimator): with 50 ppm drift, 200 us of uniform receive jitter and 2 %
// of frames read 2..20 ms late, every pose's host time is within 50 us of the truth after the
// first 10 s; a clock step is followed.
#include <gtest/gtest.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <cstring>

#include "firmware_bridge/core/bridge_core.h"
#include "firmware_bridge/host/bridge_link.h"

using namespace echosight;
using namespace echosight::can;

namespace {

struct Rng {
  std::uint64_t s;
  double uniform() {
    s ^= s << 13;
    s ^= s >> 7;
    s ^= s << 17;
    return static_cast<double>(s >> 11) / 9007199254740992.0;
  }
};

struct Result {
  double worst_after_warmup_us = 0;
  int poses = 0;
  double drift_ppm = 0;
};

// Scan time t (true), bridge timer boot + t (1 + drift), host receive H0 + t + delay.
Result run(double drift_ppm, double jitter_us, double seconds, std::int64_t step_at_s = -1,
           std::int64_t step_us = 0) {
  BridgeCore core(BridgeConfig{});
  BridgeLink link;
  Rng rng{12345};
  const TimeNs h0 = 1'000'000'000'000;  // host CLOCK_MONOTONIC at t = 0
  const std::uint64_t boot_us = 7'000'000;
  Result r;
  bool stepped = false;
  for (TimeNs t = 0; t < ns_from_seconds(seconds); t += 8'000'000) {  // 125 Hz main loop
    if (step_at_s >= 0 && !stepped && t >= step_at_s * kNsPerSecond) {
      core.inject(Fault::kClockStep, step_us);
      stepped = true;
    }
    const std::uint64_t timer =
        boot_us + static_cast<std::uint64_t>(std::llround(t * 1e-3 * (1 + drift_ppm * 1e-6)));
    PoseReading p;
    p.sample_us = timer;
    p.position_m[0] = 0.1;
    BridgeInputs in;
    in.pose = &p;
    CanFrame out[BridgeCore::kMaxOut];
    const int n = core.step(timer, in, out, BridgeCore::kMaxOut);
    for (int i = 0; i < n; ++i) {
      double delay = rng.uniform() * jitter_us * 1e3;
      if (rng.uniform() < 0.02) delay += (2 + 18 * rng.uniform()) * 1e6;  // read late
      // The kernel stamps each frame on arrival: transit (taken as 0 here: a constant the
      // one-way exchange cannot see, see docs/can-protocol.md) plus interrupt / read jitter.
      const TimeNs rx = h0 + t + static_cast<TimeNs>(delay);
      link.handle(out[i], rx);
      BridgeLink::Entry e;
      while (link.pop(&e)) {
        if (e.result != PoseSource::ReadResult::kPose) continue;
        ++r.poses;
        const double err_us = static_cast<double>(e.pose.t_sample_ns - (h0 + t)) * 1e-3;
        if (t >= 10 * kNsPerSecond && std::fabs(err_us) > r.worst_after_warmup_us &&
            !(stepped && t < (step_at_s + 10) * kNsPerSecond))
          r.worst_after_warmup_us = std::fabs(err_us);
        if (std::getenv("CAN_CLOCK_DEBUG") && std::fabs(err_us) > 30)
          std::printf("t %.3f err %.1f drift %.2f\n", t * 1e-9, err_us, link.clock().drift_ppm());
      }
    }
  }
  r.drift_ppm = link.clock().drift_ppm();
  return r;
}

}  // namespace

TEST(CanClock, FiftyPpmDriftAndJitterWithinFiftyMicroseconds) {
  for (double drift : {50.0, -50.0}) {
    const Result r = run(drift, 200, 60);
    std::printf(
        "[ can clock ] drift %+.0f ppm, 200 us jitter: worst residual %.1f us after 10 s, "
        "drift estimate %+.2f ppm, %d poses\n",
        drift, r.worst_after_warmup_us, -r.drift_ppm, r.poses);
    EXPECT_EQ(r.poses, 7500);
    EXPECT_LE(r.worst_after_warmup_us, 50.0) << "drift " << drift;
    EXPECT_NEAR(-r.drift_ppm, drift, 5.0);  // offset = host - bridge falls as the bridge runs fast
  }
}

TEST(CanClock, ResidualGrowsWithoutTheEstimatorsRobustness) {
  // The check can fail: with 20 ms of jitter the residual is far beyond 50 us.
  const Result r = run(50, 20000, 30);
  EXPECT_GT(r.worst_after_warmup_us, 50.0);
}

TEST(CanClock, ClockStepBackIsFollowedAfterRestart) {
  const Result r = run(50, 200, 40, 15, -2'000'000);
  EXPECT_LE(r.worst_after_warmup_us, 50.0);
  EXPECT_EQ(r.poses, 5000);
}

// A reader starved at start-up: every frame of the first 0.5 s is read 80 ms late (jitter on
// top), then they come promptly, and the estimate steps 80 ms back. The times handed on must
// never step back (a pose before the previous one is refused as out_of_order, a pulse before
// the previous frame's gives bad_timestamp), pulses and poses of one bridge instant must get
// one host time (a frame and its poses agree), and the mapping must meet the estimate again
// soon (at half the clock rate: 80 ms in 0.16 s). With the estimate handed on as it is
// (checked by hand, 2026-12-25), 9 poses and 2 pulses land before the latest one handed on and 2
// pulses 80 ms away from the pose of their instant.
TEST(CanClock, StartUpReadLateIsCaughtUpWithoutSteppingBack) {
  BridgeCore core(BridgeConfig{});
  BridgeLink link;
  Rng rng{777};
  const TimeNs h0 = 2'000'000'000'000;
  const std::uint64_t boot_us = 3'000'000;
  TimeNs last_pose = 0, last_pulse = 0;
  int poses = 0, pulses = 0, pose_back = 0, pulse_back = 0, disagree = 0;
  double worst_after_us = 0;
  std::uint64_t next_counter = 1;
  TimeNs pose_at_step = 0;  // this step's pose, mapped
  for (TimeNs t = 0; t < 4 * kNsPerSecond; t += 8'000'000) {
    const std::uint64_t timer = boot_us + static_cast<std::uint64_t>(t / 1000);
    PoseReading p;
    p.sample_us = timer;
    p.position_m[0] = 0.1;
    BridgeInputs in;
    in.pose = &p;
    in.sync_pulse = (t / 8'000'000) % 4 == 0;  // 31.25 Hz, on a pose's instant
    CanFrame out[BridgeCore::kMaxOut];
    const int n = core.step(timer, in, out, BridgeCore::kMaxOut);
    pose_at_step = 0;
    for (int i = 0; i < n; ++i) {
      const double late_ns = t < kNsPerSecond / 2 ? 80e6 : 0;
      const TimeNs rx = h0 + t + static_cast<TimeNs>(late_ns + rng.uniform() * 100e3);
      link.handle(out[i], rx);
      BridgeLink::Entry e;
      while (link.pop(&e)) {
        if (e.result != PoseSource::ReadResult::kPose) continue;
        ++poses;
        pose_back += e.pose.t_sample_ns <= last_pose;  // before the latest one handed on
        last_pose = std::max(last_pose, e.pose.t_sample_ns);
        pose_at_step = e.pose.t_sample_ns;
        if (t >= kNsPerSecond)  // 0.5 s after the step
          worst_after_us = std::max(
              worst_after_us, std::fabs(static_cast<double>(e.pose.t_sample_ns - (h0 + t)) * 1e-3));
      }
    }
    TimeNs pulse = 0;
    while (link.triggers()->get(next_counter, &pulse)) {  // pulses come out with the poses
      ++pulses;
      ++next_counter;
      pulse_back += pulse <= last_pulse;
      last_pulse = std::max(last_pulse, pulse);
      if (pose_at_step != 0 && std::llabs(pulse - pose_at_step) > 1000) ++disagree;
    }
  }
  std::uint64_t slewed = 0;
  for (const auto& [name, value] : link.counters())
    if (name == "clock_slewed") slewed = value;
  std::printf(
      "[ can clock ] start-up read 80 ms late: %d poses, %d pulses, %llu mapped on the slew, "
      "worst residual %.1f us from 0.5 s after the step\n",
      poses, pulses, static_cast<unsigned long long>(slewed), worst_after_us);
  EXPECT_EQ(poses, 500);
  EXPECT_GE(pulses, 120);
  EXPECT_EQ(pose_back, 0) << "a pose mapped before the one before it";
  EXPECT_EQ(pulse_back, 0) << "a pulse mapped before the one before it";
  EXPECT_EQ(disagree, 0) << "a pulse and the pose of its instant mapped apart";
  EXPECT_GE(slewed, 15u);  // 0.16 s of the slew at 125 poses/s and 31 pulses/s
  EXPECT_LE(worst_after_us, 150.0);
}
