// A bounded, deterministic fuzz run of the host's decoding path (the libFuzzer target's body,
// firmware_bridge/fuzz/can_fuzz_one.h) plus mutations of valid bridge traffic: no crash (and,
// in the sanitizer build, no UB), and every pose the decoder lets through is within the DBC's
// ranges with a unit quaternion.
#include <gtest/gtest.h>

#include <cerrno>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <vector>

#include "firmware_bridge/core/bridge_core.h"
#include "firmware_bridge/fuzz/can_fuzz_one.h"
#include "firmware_bridge/host/can_decoder.h"

using namespace echosight::can;

namespace {
std::uint64_t next(std::uint64_t* s) {
  *s ^= *s << 13;
  *s ^= *s >> 7;
  *s ^= *s << 17;
  return *s;
}
}  // namespace

TEST(CanFuzz, RandomInputsThroughTheDecoderPath) {
  std::uint64_t s = 0xC0FFEE;
  std::uint8_t buf[700];
  const int runs = ECHOSIGHT_SANITIZER_RUN ? 3000 : 20000;
  for (int r = 0; r < runs; ++r) {
    const std::size_t n = next(&s) % sizeof buf;
    for (std::size_t i = 0; i < n; ++i) buf[i] = static_cast<std::uint8_t>(next(&s));
    if (r % 3 == 0 && n > 30) {  // candump-looking text
      const char* prefix = "(1436509052.249713) can0 1";
      std::memcpy(buf, prefix, std::strlen(prefix));
    }
    ASSERT_GE(can_fuzz_one(buf, n), 0) << "an invalid pose got through, run " << r;
  }
}

// The seed layout (can_fuzz_append, used by scripts/fuzz-can's corpus) carries real bridge
// traffic into the decoder: poses, sync pulses and clock frames come out the other end.
TEST(CanFuzz, SeedLayoutCarriesBridgeTrafficIntoTheDecoder) {
  for (bool fd : {false, true}) {
    BridgeConfig cfg;
    cfg.fd_pose = fd;
    BridgeCore core(cfg);
    std::uint8_t buf[4096];
    std::size_t used = 0;
    int frames = 0;
    CanDecoder direct;
    for (int k = 0; k < 20; ++k) {
      PoseReading p;
      p.sample_us = 1'000'000 + static_cast<std::uint64_t>(k) * 8000;
      p.position_m[1] = 0.01 * k;
      BridgeInputs in;
      in.pose = &p;
      in.sync_pulse = true;
      CanFrame out[BridgeCore::kMaxOut];
      const int n = core.step(p.sample_us, in, out, BridgeCore::kMaxOut);
      for (int i = 0; i < n; ++i) {
        ASSERT_TRUE(can_fuzz_append(out[i], buf, sizeof buf, &used));
        direct.decode(out[i]);
        ++frames;
      }
    }
    EXPECT_EQ(direct.stats().poses.load(), 20u);
    for (const auto& r : direct.stats().rejects) EXPECT_EQ(r.load(), 0u);
    // Every frame the bridge sent decodes into an event, except the 3 classic pose parts that
    // only complete the fourth.
    const int events = can_fuzz_one(buf, used);
    EXPECT_EQ(events, fd ? frames : frames - 3 * 20) << (fd ? "fd" : "classic");
    CanFrame big;
    big.len = 64;
    std::size_t full = sizeof buf - 10;
    EXPECT_FALSE(can_fuzz_append(big, buf, sizeof buf, &full));  // does not fit: refused
  }
}

// The fuzz body's pose check is a real oracle: a CAN FD pose whose quaternion is far from unit
// (CRC and counter correct; built by hand, the firmware core normalises what it sends) must be
// rejected by the decoder, or can_fuzz_one reports -1. The input the fuzzer found is in
// fuzz/regressions/.
TEST(CanFuzz, NonUnitQuaternionIsRejectedNotPassedOn) {
  const MessageDef& m = *find_message(id::kPoseFd);
  CanDecoder dec;
  std::uint8_t buf[1024];
  std::size_t used = 0;
  for (int k = 0; k < 2; ++k) {
    CanFrame f;
    begin_frame(m, &f);
    set_raw(f.data, m.signals[sig::kPoseSeq], k);
    set_raw(f.data, m.signals[sig::kSampleTime], 1'000'000 + 8000 * k);
    const double q[4] = {0, 0, 0, k == 0 ? 1.0 : 0.8};  // |q|^2 = 0.64 for the second
    for (int a = 0; a < 4; ++a) set_physical(f.data, m.signals[sig::kFdQuat + a], q[a]);
    protect_frame(m, static_cast<std::uint8_t>(k), &f);
    ASSERT_TRUE(can_fuzz_append(f, buf, sizeof buf, &used));
    const DecodedEvent e = dec.decode(f);
    if (k == 0) {
      EXPECT_EQ(e.kind, DecodedEvent::Kind::kPose);
    } else {
      EXPECT_EQ(e.kind, DecodedEvent::Kind::kRejected);
      EXPECT_EQ(e.reject, CanReject::kOutOfRange);
    }
  }
  EXPECT_GE(can_fuzz_one(buf, used), 0);
}

TEST(CanFuzz, MutatedBridgeTrafficNeverYieldsAnInvalidPose) {
  BridgeCore core(BridgeConfig{});
  BridgeConfig fdc;
  fdc.fd_pose = true;
  BridgeCore fd_core(fdc);
  CanDecoder dec;
  std::uint64_t s = 77;
  int poses = 0;
  for (int k = 0; k < (ECHOSIGHT_SANITIZER_RUN ? 2000 : 20000); ++k) {
    PoseReading p;
    p.sample_us = 1'000'000 + static_cast<std::uint64_t>(k) * 2000;
    p.position_m[0] = 0.3;
    p.orientation_xyzw[2] = std::sin(0.001 * k);
    p.orientation_xyzw[3] = std::cos(0.001 * k);
    BridgeInputs in;
    in.pose = &p;
    in.sync_pulse = k % 7 == 0;
    CanFrame out[BridgeCore::kMaxOut];
    const int n = (k % 2 ? fd_core : core).step(p.sample_us, in, out, BridgeCore::kMaxOut);
    for (int i = 0; i < n; ++i) {
      CanFrame f = out[i];
      switch (next(&s) % 4) {
        case 0:
          f.data[next(&s) % 64] ^= static_cast<std::uint8_t>(1u << (next(&s) % 8));
          break;
        case 1:
          f.len = static_cast<std::uint8_t>(next(&s) % 65);
          break;
        case 2:
          f.id = static_cast<std::uint32_t>(0x100 + next(&s) % 0x30);
          break;
        default:
          break;  // unchanged
      }
      const DecodedEvent e = dec.decode(f);
      if (e.kind != DecodedEvent::Kind::kPose) continue;
      ++poses;
      double n2 = 0;
      for (int a = 0; a < 4; ++a) {
        ASSERT_TRUE(std::isfinite(e.pose.orientation_xyzw[a]));
        n2 += e.pose.orientation_xyzw[a] * e.pose.orientation_xyzw[a];
      }
      EXPECT_NEAR(n2, 1.0, 1e-4);
      for (int a = 0; a < 3; ++a) EXPECT_LE(std::fabs(e.pose.position_m[a]), 4.0);
    }
  }
  EXPECT_GT(poses, 100);  // plenty got through unharmed
  EXPECT_GT(dec.stats().rejects[static_cast<int>(CanReject::kBadCrc)].load(), 100u);
}

// Inputs the libFuzzer target once failed on (firmware_bridge/fuzz/regressions/, each named for
// what it found): they must pass the decoding path now.
TEST(CanFuzz, RegressionInputsPass) {
  const std::filesystem::path dir =
      std::filesystem::path(ECHOSIGHT_SOURCE_DIR) / "firmware_bridge/fuzz/regressions";
  int files = 0;
  for (const auto& e : std::filesystem::directory_iterator(dir)) {
    if (e.path().extension() != ".bin") continue;
    std::ifstream f(e.path(), std::ios::binary);
    const std::vector<std::uint8_t> bytes((std::istreambuf_iterator<char>(f)),
                                          std::istreambuf_iterator<char>());
    EXPECT_GE(can_fuzz_one(bytes.data(), bytes.size()), 0) << e.path();
    ++files;
  }
  EXPECT_GE(files, 1) << "no regression inputs in " << dir;
}
