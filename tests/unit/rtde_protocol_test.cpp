// RTDE codec, packet framing under garbage / truncation / oversized packets (a bounded fuzz
// loop), the rotation-vector conversion and the clock offset estimator.
#include "pipeline/sources/rtde/rtde_protocol.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <cstring>
#include <random>
#include <vector>

#include "pipeline/sources/clock_offset_estimator.h"
#include "pipeline/sources/rtde/rotation_vector.h"

using namespace echosight;
using namespace echosight::rtde;

namespace {

// Feeds bytes in chunks of `chunk` and collects every packet (type, payload copy) and error.
struct Framed {
  std::vector<std::pair<std::uint8_t, std::vector<std::uint8_t>>> packets;
  int garbage = 0, oversized = 0;
};
Framed frame(const std::vector<std::uint8_t>& bytes, std::size_t chunk) {
  PacketReader r;
  Framed f;
  std::size_t pos = 0;
  for (;;) {
    PacketView v;
    const RtdeParseError e = r.next(&v);
    if (e == RtdeParseError::kNone) {
      EXPECT_LE(v.payload_size + kHeaderSize, kMaxPacketSize);
      f.packets.emplace_back(v.type,
                             std::vector<std::uint8_t>(v.payload, v.payload + v.payload_size));
      continue;
    }
    if (e == RtdeParseError::kGarbage) ++f.garbage;
    if (e == RtdeParseError::kOversized) ++f.oversized;
    if (e != RtdeParseError::kNeedMore) continue;
    if (pos >= bytes.size()) break;
    std::uint8_t* dst = r.write_ptr();  // compacts first, so write_space() is what is free
    const std::size_t n = std::min({chunk, bytes.size() - pos, r.write_space()});
    std::memcpy(dst, bytes.data() + pos, n);
    r.commit(n);
    pos += n;
  }
  return f;
}

void append(std::vector<std::uint8_t>* v, const std::uint8_t* b, std::size_t n) {
  v->insert(v->end(), b, b + n);
}

PacketView view(const std::vector<std::uint8_t>& payload, std::uint8_t type) {
  return PacketView{type, payload.data(), payload.size()};
}

}  // namespace

TEST(RtdeCodec, EveryPacketRoundTrips) {
  std::uint8_t b[kMaxPacketSize];
  std::vector<std::uint8_t> s;
  append(&s, b, encode_request_protocol_version(b, sizeof b, 2));
  append(&s, b, encode_empty(b, sizeof b, kGetUrcontrolVersion));
  append(&s, b, encode_setup_outputs(b, sizeof b, 125.0, "timestamp,actual_TCP_pose,actual_q"));
  append(&s, b, encode_controller_version(b, sizeof b, {5, 15, 2, 123456}));
  append(&s, b, encode_setup_outputs_reply(b, sizeof b, 7, "DOUBLE,VECTOR6D,VECTOR6D"));
  append(&s, b, encode_accepted(b, sizeof b, kStart, true));
  const double vals[13] = {12.5, 0.1, -0.2, 0.3, 1.0, -2.0, 3.0, 0, 1, 2, 3, 4, 5};
  append(&s, b, encode_data_package(b, sizeof b, 7, vals, 13));
  append(&s, b, encode_text_message(b, sizeof b, "hello robot", "RTDE", kWarning));
  // Header: big-endian size, then type.
  ASSERT_EQ(s[0], 0);
  ASSERT_EQ(s[1], 5);
  ASSERT_EQ(s[2], 'V');
  for (std::size_t chunk : {std::size_t{1}, std::size_t{7}, std::size_t{4096}}) {
    const Framed f = frame(s, chunk);
    ASSERT_EQ(f.packets.size(), 8u) << chunk;
    EXPECT_EQ(f.garbage + f.oversized, 0);
    std::uint16_t v16;
    EXPECT_TRUE(decode_u16(view(f.packets[0].second, 'V'), &v16));
    EXPECT_EQ(v16, 2);
    EXPECT_EQ(f.packets[1].first, 'v');
    EXPECT_TRUE(f.packets[1].second.empty());
    double freq;
    std::string_view names;
    ASSERT_TRUE(decode_setup_outputs(view(f.packets[2].second, 'O'), &freq, &names));
    EXPECT_EQ(freq, 125.0);
    EXPECT_EQ(names, "timestamp,actual_TCP_pose,actual_q");
    ControllerVersion cv;
    ASSERT_TRUE(decode_controller_version(view(f.packets[3].second, 'v'), &cv));
    EXPECT_EQ(cv.major, 5u);
    EXPECT_EQ(cv.minor, 15u);
    EXPECT_EQ(cv.bugfix, 2u);
    EXPECT_EQ(cv.build, 123456u);
    std::uint8_t id;
    std::string_view types;
    ASSERT_TRUE(decode_setup_outputs_reply(view(f.packets[4].second, 'O'), &id, &types));
    EXPECT_EQ(id, 7);
    EXPECT_EQ(types, "DOUBLE,VECTOR6D,VECTOR6D");
    std::uint8_t acc;
    EXPECT_TRUE(decode_u8(view(f.packets[5].second, 'S'), &acc));
    EXPECT_EQ(acc, 1);
    const auto& d = f.packets[6].second;
    ASSERT_EQ(d.size(), 1u + 13 * 8);
    EXPECT_EQ(d[0], 7);
    for (int i = 0; i < 13; ++i) EXPECT_EQ(get_f64(d.data() + 1 + 8 * i), vals[i]);
    TextMessage m;
    ASSERT_TRUE(decode_text_message(view(f.packets[7].second, 'M'), &m));
    EXPECT_EQ(m.message, "hello robot");
    EXPECT_EQ(m.source, "RTDE");
    EXPECT_EQ(m.level, kWarning);
  }
  // Doubles are IEEE-754 big-endian: 1.0 = 3F F0 00 ...
  std::uint8_t one[8];
  put_f64(one, 1.0);
  EXPECT_EQ(one[0], 0x3F);
  EXPECT_EQ(one[1], 0xF0);
}

TEST(RtdeCodec, EncodersRefuseWhatDoesNotFit) {
  std::uint8_t b[16];
  EXPECT_EQ(encode_setup_outputs(b, sizeof b, 125, "timestamp,actual_TCP_pose"), 0u);
  std::vector<std::uint8_t> big(kMaxPacketSize + 100);
  std::string names(kMaxPacketSize, 'x');
  EXPECT_EQ(encode_setup_outputs(big.data(), big.size(), 125, names), 0u);
  EXPECT_EQ(encode_text_message(big.data(), big.size(), std::string(300, 'a'), "s", 0), 0u);
}

TEST(RtdeCodec, DecodersRejectWrongShapes) {
  const std::vector<std::uint8_t> empty, two = {1, 2}, m_bad = {5, 'a', 'b'};
  std::uint8_t u8;
  std::uint16_t u16;
  ControllerVersion cv;
  TextMessage m;
  EXPECT_FALSE(decode_u8(view(empty, 'S'), &u8));
  EXPECT_FALSE(decode_u8(view(two, 'S'), &u8));
  EXPECT_FALSE(decode_u16(view(empty, 'V'), &u16));
  EXPECT_FALSE(decode_controller_version(view(two, 'v'), &cv));
  EXPECT_FALSE(decode_text_message(view(m_bad, 'M'), &m));  // length says 5, 2 bytes follow
  EXPECT_FALSE(decode_text_message(view(empty, 'M'), &m));
}

TEST(RtdeFraming, GarbageBetweenPacketsIsReportedOnceAndSkipped) {
  std::uint8_t b[kMaxPacketSize];
  std::vector<std::uint8_t> s;
  append(&s, b, encode_accepted(b, sizeof b, kStart, true));
  for (int i = 0; i < 40; ++i) s.push_back(0xEE);  // 0xEE is no packet type
  append(&s, b, encode_accepted(b, sizeof b, kPause, true));
  const Framed f = frame(s, 5);
  ASSERT_EQ(f.packets.size(), 2u);
  EXPECT_EQ(f.packets[1].first, 'P');
  EXPECT_EQ(f.garbage, 1);
}

TEST(RtdeFraming, OversizedPacketIsSkippedWholeAndFramingHolds) {
  std::vector<std::uint8_t> s = {0xEA, 0x60, 'U'};  // 60000 bytes announced
  s.resize(60000, 0x55);
  std::uint8_t b[kMaxPacketSize];
  append(&s, b, encode_accepted(b, sizeof b, kStart, true));
  const Framed f = frame(s, 1500);
  EXPECT_EQ(f.oversized, 1);
  EXPECT_EQ(f.garbage, 0);
  ASSERT_EQ(f.packets.size(), 1u);
  EXPECT_EQ(f.packets[0].first, 'S');
}

TEST(RtdeFraming, TruncatedPacketWaitsAndSizeBelowHeaderIsGarbage) {
  std::uint8_t b[kMaxPacketSize];
  const double v[7] = {1, 2, 3, 4, 5, 6, 7};
  const std::size_t n = encode_data_package(b, sizeof b, 1, v, 7);
  std::vector<std::uint8_t> s(b, b + n - 1);  // last byte missing
  EXPECT_EQ(frame(s, 3).packets.size(), 0u);
  const std::vector<std::uint8_t> tiny = {0, 1, 'U', 0, 2, 'S'};  // size 1 and 2: impossible
  const Framed f = frame(tiny, 6);
  EXPECT_EQ(f.packets.size(), 0u);
  EXPECT_EQ(f.garbage, 1);
}

TEST(RtdeFraming, FuzzNeverCrashesAndRecoversValidPackets) {
  std::mt19937_64 rng(20240611);
  std::uint8_t b[kMaxPacketSize];
  const double v[13] = {1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13};
  std::vector<std::uint8_t> good;
  for (int i = 0; i < 20; ++i) append(&good, b, encode_data_package(b, sizeof b, 1, v, 13));
  int recovered = 0;
  for (int iter = 0; iter < 3000; ++iter) {
    std::vector<std::uint8_t> s;
    const int mode = iter % 4;
    if (mode == 0) {  // pure noise
      s.resize(rng() % 9000);
      for (auto& c : s) c = static_cast<std::uint8_t>(rng());
    } else if (mode == 1) {  // valid stream with bit flips
      s = good;
      for (int k = 0; k < 1 + static_cast<int>(rng() % 8); ++k)
        s[rng() % s.size()] ^= 1u << (rng() % 8);
    } else if (mode == 2) {  // truncated anywhere
      s.assign(good.begin(), good.begin() + static_cast<long>(rng() % good.size()));
    } else {  // noise then a valid stream: the reader must find the packets again
      s.resize(rng() % 300);
      for (auto& c : s) c = static_cast<std::uint8_t>(rng() | 0x80);  // types >= 0x80 are unknown
      s.insert(s.end(), good.begin(), good.end());
    }
    const Framed f = frame(s, 1 + rng() % 3000);
    for (const auto& p : f.packets) {
      // Decoders on whatever came out must not crash either.
      PacketView pv{p.first, p.second.data(), p.second.size()};
      std::uint8_t u8;
      ControllerVersion cv;
      TextMessage m;
      double fr;
      std::string_view sv;
      decode_u8(pv, &u8);
      decode_controller_version(pv, &cv);
      decode_text_message(pv, &m);
      decode_setup_outputs(pv, &fr, &sv);
      decode_setup_outputs_reply(pv, &u8, &sv);
    }
    if (mode == 3) {
      int ok = 0;
      for (const auto& p : f.packets) ok += p.first == 'U' && p.second.size() == 1 + 13 * 8;
      recovered += ok >= 19;  // at most the first one can be eaten by a false header
    }
  }
  EXPECT_EQ(recovered, 750);
}

TEST(RtdeRotationVector, MatchesEigenAngleAxisAndRoundTrips) {
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> u(-1, 1);
  double worst = 0;
  for (int i = 0; i < 2000; ++i) {
    Eigen::Vector3d axis(u(rng), u(rng), u(rng));
    axis.normalize();
    const double angle = i == 0 ? 0.0 : i == 1 ? 1e-9 : i == 2 ? M_PI : std::fabs(u(rng)) * M_PI;
    const Eigen::Vector3d rv = axis * angle;
    double q[4];
    rotation_vector_to_quaternion(rv.data(), q);
    const Eigen::Quaterniond ref(Eigen::AngleAxisd(angle, axis));
    const double d = std::min((Eigen::Vector4d(q[0], q[1], q[2], q[3]) - ref.coeffs()).norm(),
                              (Eigen::Vector4d(q[0], q[1], q[2], q[3]) + ref.coeffs()).norm());
    worst = std::max(worst, d);
    double back[3];
    quaternion_to_rotation_vector(q, back);
    if (angle < M_PI - 1e-6) {  // at pi, rv and -rv are the same rotation
      for (int a = 0; a < 3; ++a) EXPECT_NEAR(back[a], rv[a], 1e-12) << i;
    }
  }
  EXPECT_LT(worst, 1e-14);
  // A UR-style example: rx=0, ry=pi (tool flipped), rz=0 -> quaternion (0, 1, 0, 0).
  const double flip[3] = {0, M_PI, 0};
  double q[4];
  rotation_vector_to_quaternion(flip, q);
  EXPECT_NEAR(q[1], 1.0, 1e-15);
  EXPECT_NEAR(q[3], 0.0, 1e-15);
}

TEST(RtdeClockOffset, TracksOffsetAndDriftThroughJitterAndOutliers) {
  std::mt19937_64 rng(3);
  std::exponential_distribution<double> jitter(1.0 / 200e3);  // mean 200 us above the floor
  ClockOffsetEstimator est;
  const double drift = 80e-6;  // host clock runs 80 ppm fast
  const TimeNs offset0 = 5'000'000'000;
  double worst = 0;
  for (int k = 0; k < 125 * 60; ++k) {
    const TimeNs dev = static_cast<TimeNs>(k) * 8'000'000;
    const double true_host = static_cast<double>(dev) * (1 + drift) + static_cast<double>(offset0);
    double lat = 30e3 + jitter(rng);
    if (k % 97 == 0) lat += 50e6;  // a 50 ms hiccup
    est.feed(dev, static_cast<TimeNs>(true_host + lat));
    TimeNs mapped;
    ASSERT_TRUE(est.to_host(dev, &mapped));
    if (k > 125 * 20)
      worst = std::max(worst, std::fabs(static_cast<double>(mapped) - (true_host + 30e3)));
  }
  EXPECT_LT(worst, 100e3) << "mapping off by " << worst / 1e3 << " us";
  EXPECT_NEAR(est.drift_ppm(), 80, 20);
  EXPECT_EQ(est.resets(), 0u);
}

TEST(RtdeClockOffset, ControllerRestartResetsTheEstimate) {
  ClockOffsetEstimator est;
  TimeNs h;
  EXPECT_FALSE(est.to_host(0, &h));
  for (int k = 0; k < 100; ++k)
    est.feed(1'000'000'000 + k * 8'000'000LL, 7'000'000'000 + k * 8'000'000LL);
  // The controller rebooted: its clock starts again at 0.
  est.feed(0, 7'900'000'000);
  EXPECT_EQ(est.resets(), 1u);
  ASSERT_TRUE(est.to_host(0, &h));
  EXPECT_EQ(h, 7'900'000'000);
}
