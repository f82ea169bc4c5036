// Poses, pulses and time syncs through the firmware core and back through the host decoder,
// classic (4 frames) and CAN FD (1 frame); the host command path; BridgeCore's timing.
#include <gtest/gtest.h>

#include <cmath>

#include "firmware_bridge/core/bridge_core.h"
#include "firmware_bridge/host/can_decoder.h"

using namespace echosight::can;

namespace {

PoseReading pose_at(int k) {
  PoseReading p;
  p.sample_us = 5'000'000 + static_cast<std::uint64_t>(k) * 8000;
  p.position_m[0] = 0.4 + 1e-3 * k;
  p.position_m[1] = -0.25 + 2e-4 * k;
  p.position_m[2] = 0.31234567;
  const double a = 0.01 * k, n = std::sqrt(0.2 * 0.2 + 0.5 * 0.5 + 0.1 * 0.1);
  const double s = std::sin(a / 2);
  p.orientation_xyzw[0] = s * 0.2 / n;
  p.orientation_xyzw[1] = s * 0.5 / n;
  p.orientation_xyzw[2] = -s * 0.1 / n;
  p.orientation_xyzw[3] = (k % 2 ? -1 : 1) * std::cos(a / 2);  // sign must not matter
  if (k % 2)
    for (int i = 0; i < 3; ++i) p.orientation_xyzw[i] = -p.orientation_xyzw[i];
  return p;
}

void roundtrip(bool fd, double pos_tol, double q_tol) {
  BridgeConfig cfg;
  cfg.fd_pose = fd;
  BridgeCore core(cfg);
  CanDecoder dec;
  int poses = 0, syncs = 0;
  for (int k = 0; k < 300; ++k) {
    const PoseReading p = pose_at(k);
    BridgeInputs in;
    in.pose = &p;
    in.sync_pulse = (k % 4) == 0;
    CanFrame out[BridgeCore::kMaxOut];
    const int n = core.step(p.sample_us, in, out, BridgeCore::kMaxOut);
    for (int i = 0; i < n; ++i) {
      EXPECT_EQ(out[i].is_fd(), fd && out[i].id == id::kPoseFd);
      const DecodedEvent e = dec.decode(out[i]);
      ASSERT_NE(e.kind, DecodedEvent::Kind::kRejected)
          << can_reject_name(e.reject) << " id " << out[i].id;
      if (e.kind == DecodedEvent::Kind::kPose) {
        ++poses;
        EXPECT_EQ(e.pose.sample_us, p.sample_us);
        for (int a = 0; a < 3; ++a) {
          EXPECT_NEAR(e.pose.position_m[a], p.position_m[a], pos_tol);
        }
        // The rotation between sent and received (q and -q are one rotation; w is rebuilt in
        // the classic form, so compare angles, not components).
        double dm = 0, dp = 0;  // |q1 - q2|, |q1 + q2|; the angle is about twice the smaller
        for (int a = 0; a < 4; ++a) {
          dm += std::pow(e.pose.orientation_xyzw[a] - p.orientation_xyzw[a], 2);
          dp += std::pow(e.pose.orientation_xyzw[a] + p.orientation_xyzw[a], 2);
        }
        EXPECT_LT(2 * std::sqrt(std::min(dm, dp)), q_tol) << "pose " << k;
      }
      if (e.kind == DecodedEvent::Kind::kFrameSync) {
        EXPECT_EQ(e.frame_counter, static_cast<std::uint64_t>(syncs));
        EXPECT_EQ(e.pulse_us, p.sample_us);
        ++syncs;
      }
    }
  }
  EXPECT_EQ(poses, 300);
  EXPECT_EQ(syncs, 75);
  EXPECT_EQ(dec.stats().time_syncs.load(), 24u);  // 2.4 s of steps, one every 100 ms
}

}  // namespace

TEST(CanCodec, ClassicPoseRoundTrip) { roundtrip(false, 0.51e-6, 2e-6); }
TEST(CanCodec, FdPoseRoundTrip) { roundtrip(true, 0.51e-7, 1e-7); }

TEST(CanCodec, CoreSendsTimeSyncAndHeartbeatOnTheirPeriods) {
  BridgeCore core(BridgeConfig{});
  CanDecoder dec;
  int ts = 0, hb = 0;
  std::uint64_t last_ts_us = 0;
  for (std::uint64_t t = 1'000'000; t < 4'000'000; t += 1000) {
    CanFrame out[BridgeCore::kMaxOut];
    const int n = core.step(t, BridgeInputs{}, out, BridgeCore::kMaxOut);
    for (int i = 0; i < n; ++i) {
      const DecodedEvent e = dec.decode(out[i]);
      if (e.kind == DecodedEvent::Kind::kTimeSync) {
        if (ts++ > 0) {
          EXPECT_EQ(e.bridge_us - last_ts_us, 100'000u);
        }
        last_ts_us = e.bridge_us;
        EXPECT_EQ(e.bridge_us, t);
      }
      if (e.kind == DecodedEvent::Kind::kHeartbeat) {
        ++hb;
        EXPECT_EQ(e.state, BridgeState::kScanning);
      }
    }
  }
  EXPECT_EQ(ts, 30);
  EXPECT_EQ(hb, 3);
  for (int r = 1; r < static_cast<int>(CanReject::kCount); ++r)
    EXPECT_EQ(dec.stats().rejects[r].load(), 0u) << can_reject_name(static_cast<CanReject>(r));
}

TEST(CanCodec, HostCommandsStopStartMarkAndSetRate) {
  BridgeConfig cfg;
  BridgeCore core(cfg);
  auto command = [](Command c, int counter, int rate = 0) {
    const MessageDef& m = *find_message(id::kHostCommand);
    CanFrame f;
    begin_frame(m, &f);
    set_raw(f.data, m.signals[sig::kCommand], static_cast<std::int64_t>(c));
    set_raw(f.data, m.signals[sig::kPoseRate], rate);
    protect_frame(m, static_cast<std::uint8_t>(counter), &f);
    return f;
  };
  const PoseReading p = pose_at(0);
  CanFrame out[BridgeCore::kMaxOut];
  BridgeInputs in;
  in.pose = &p;
  EXPECT_GE(core.step(1000, in, out, BridgeCore::kMaxOut), 4);
  CanFrame stop = command(Command::kStop, 0);
  in.rx = &stop;
  in.rx_count = 1;
  int n = core.step(2000, in, out, BridgeCore::kMaxOut);
  for (int i = 0; i < n; ++i) EXPECT_NE(out[i].id, id::kPoseTime) << "poses after Stop";
  EXPECT_EQ(core.state(), BridgeState::kIdle);
  CanFrame more[3] = {command(Command::kMarker, 1), command(Command::kSetPoseRate, 2, 500),
                      command(Command::kStart, 3)};
  in.rx = more;
  in.rx_count = 3;
  n = core.step(3000, in, out, BridgeCore::kMaxOut);
  EXPECT_EQ(core.markers(), 1u);
  EXPECT_EQ(core.pose_rate_hz(), 500);
  EXPECT_EQ(core.state(), BridgeState::kScanning);
  CanFrame bad = command(Command::kStop, 4);
  bad.data[3] ^= 1;  // CRC no longer matches: ignored and counted
  in.rx = &bad;
  in.rx_count = 1;
  core.step(4000, in, out, BridgeCore::kMaxOut);
  EXPECT_EQ(core.state(), BridgeState::kScanning);
  EXPECT_EQ(core.commands_rejected(), 1u);
}
