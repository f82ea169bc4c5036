// EchoFilter on synthetic fan images whose echo ranges are known exactly.
#include "pipeline/echo/echo_filter.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <vector>

#include "pipeline/sim/sim_config.h"

using namespace echosight;

namespace {

struct EchoRangeProfile {
  double range_px(double angle) const { return 300.0 + 60.0 * std::sin(2.0 * angle); }
};

// Draws a fan image: background speckle (Rayleigh envelope, as a B-mode display shows) of the
// given mean, a Gaussian echo (sigma 1.2 px) at
// range R(angle), its reverberation at 2R - r0 (stronger than the first, to make sure the
// filter keeps the first, not the brightest), and a bright overlay block outside the fan.
std::vector<std::uint8_t> draw(const FanGeometry& fan, double background, double echo, bool reverb,
                               unsigned seed = 1) {
  std::vector<std::uint8_t> img(static_cast<std::size_t>(fan.image_width) * fan.image_height, 0);
  std::mt19937 rng(seed);
  std::exponential_distribution<double> speckle(1.0);
  const EchoRangeProfile s;
  for (int y = 0; y < fan.image_height; ++y) {
    for (int x = 0; x < fan.image_width; ++x) {
      std::uint8_t& p = img[static_cast<std::size_t>(y) * fan.image_width + x];
      if (!fan.contains(x, y)) {
        p = (x < 60 && y > 500) ? 255 : 0;  // overlay text block outside the fan
        continue;
      }
      const double dx = x - fan.origin_x_px, dy = y - fan.origin_y_px;
      const double r = std::hypot(dx, dy), a = std::atan2(dx, dy);
      const double R = s.range_px(a);
      double v = background * std::sqrt(speckle(rng)) / 0.8862;  // Rayleigh, mean `background`
      v += echo * std::exp(-0.5 * std::pow((r - R) / 1.2, 2));
      if (reverb)
        v += 1.2 * echo * std::exp(-0.5 * std::pow((r - (2 * R - fan.radius_start_px)) / 1.2, 2));
      p = static_cast<std::uint8_t>(std::clamp(v, 0.0, 255.0));
    }
  }
  return img;
}

EchoFilterParams params() {
  EchoFilterParams p;
  p.mm_per_px = kSimMmPerPx;
  return p;
}

}  // namespace

TEST(EchoFilter, FindsFirstEchoOnEveryBeamWithinHalfAPixel) {
  const FanGeometry fan = default_sim_fan();
  EchoFilter f(fan, params());
  const auto img = draw(fan, 0.0, 200.0, /*reverb=*/true);
  std::vector<Echo> out(kMaxBeams);
  EchoFrameStats st;
  const std::uint32_t n = f.process(img.data(), out.data(), &st);
  // Beams whose echo lies outside the frame (the fan is clipped by the image edges) have none.
  int checked = 0;
  double worst = 0;
  for (std::uint32_t i = 0; i < n; ++i) {
    const double R = EchoRangeProfile().range_px(out[i].angle_rad);
    worst = std::max(worst, std::fabs(out[i].range_px - R));
    ++checked;
  }
  EXPECT_GT(checked, 200) << "most of the 256 beams cross the echo inside the frame";
  EXPECT_LT(worst, 0.5) << "echo range error in pixels";
  EXPECT_EQ(st.echoes, n);
}

TEST(EchoFilter, KeepsFirstEchoNotTheBrighterReverberation) {
  const FanGeometry fan = default_sim_fan();
  EchoFilter f(fan, params());
  const auto img = draw(fan, 0.0, 150.0, true);
  std::vector<Echo> out(kMaxBeams);
  const std::uint32_t n = f.process(img.data(), out.data(), nullptr);
  ASSERT_GT(n, 0u);
  for (std::uint32_t i = 0; i < n; ++i)
    EXPECT_NEAR(out[i].range_px, EchoRangeProfile().range_px(out[i].angle_rad), 1.0)
        << "beam " << out[i].beam;
}

TEST(EchoFilter, IgnoresOverlaysOutsideTheFanAndBlankFrames) {
  const FanGeometry fan = default_sim_fan();
  EchoFilter f(fan, params());
  std::vector<std::uint8_t> img(static_cast<std::size_t>(fan.image_width) * fan.image_height, 0);
  for (int y = 0; y < fan.image_height; ++y)
    for (int x = 0; x < fan.image_width; ++x)
      if (!fan.contains(x, y)) img[static_cast<std::size_t>(y) * fan.image_width + x] = 255;
  std::vector<Echo> out(kMaxBeams);
  EXPECT_EQ(f.process(img.data(), out.data(), nullptr), 0u)
      << "white overlays outside the fan are not echoes";
  std::fill(img.begin(), img.end(), 0);
  EXPECT_EQ(f.process(img.data(), out.data(), nullptr), 0u) << "an empty fan has no echoes";
}

TEST(EchoFilter, NoiseAdaptiveThresholdRejectsBrightSpeckle) {
  const FanGeometry fan = default_sim_fan();
  EchoFilterParams p = params();
  p.threshold_abs = 20;  // low on purpose: only the adaptive part can save us
  EchoFilter f(fan, p);
  const auto noise_only = draw(fan, 12.0, 0.0, false, 7);
  std::vector<Echo> out(kMaxBeams);
  EchoFrameStats st;
  const std::uint32_t n = f.process(noise_only.data(), out.data(), &st);
  EXPECT_GT(st.threshold, 20.0f) << "threshold followed the noise";
  EXPECT_LT(n, 5u) << "speckle alone must not make echoes on most beams";
  const auto with_echo = draw(fan, 12.0, 220.0, false, 7);
  const std::uint32_t m = f.process(with_echo.data(), out.data(), &st);
  EXPECT_GT(m, 200u);
  int close = 0;
  for (std::uint32_t i = 0; i < m; ++i)
    if (std::fabs(out[i].range_px - EchoRangeProfile().range_px(out[i].angle_rad)) < 2.0) ++close;
  EXPECT_GT(close, static_cast<int>(0.97 * m));
}

TEST(EchoFilter, NearFieldBlankingHidesRingDown) {
  const FanGeometry fan = default_sim_fan();
  EchoFilterParams p = params();
  p.blank_near_mm = 3.0;
  EchoFilter f(fan, p);
  auto img = draw(fan, 0.0, 200.0, false);
  // Ring-down: a bright band right at the probe face (first 2 mm).
  for (int y = 0; y < fan.image_height; ++y)
    for (int x = 0; x < fan.image_width; ++x) {
      const double r = std::hypot(x - fan.origin_x_px, y - fan.origin_y_px);
      if (fan.contains(x, y) && r < fan.radius_start_px + 2.0 / kSimMmPerPx)
        img[static_cast<std::size_t>(y) * fan.image_width + x] = 250;
    }
  std::vector<Echo> out(kMaxBeams);
  const std::uint32_t n = f.process(img.data(), out.data(), nullptr);
  ASSERT_GT(n, 200u);
  for (std::uint32_t i = 0; i < n; ++i)
    EXPECT_NEAR(out[i].range_px, EchoRangeProfile().range_px(out[i].angle_rad), 1.0);
}

TEST(EchoFilter, RejectsBadParametersWithTheirName) {
  const FanGeometry fan = default_sim_fan();
  EchoFilterParams p = params();
  p.beams = kMaxBeams + 1;
  try {
    EchoFilter f(fan, p);
    FAIL() << "accepted too many beams";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("echo.beams"), std::string::npos) << e.what();
  }
  FanGeometry empty = fan;
  empty.origin_y_px = 5000;  // the whole fan lies below the frame
  empty.radius_stop_px = 600;
  EXPECT_THROW(EchoFilter(empty, params()), std::invalid_argument);
  FanGeometry bad = fan;
  bad.angle_min_rad = bad.angle_max_rad;
  EXPECT_THROW(EchoFilter(bad, params()), std::invalid_argument);
}

TEST(EchoFilter, LinearProbeBeamsAreColumns) {
  FanGeometry fan;
  fan.kind = FanGeometry::Kind::kLinear;
  fan.image_width = 200;
  fan.image_height = 300;
  fan.origin_y_px = 10;
  fan.radius_start_px = 0;
  fan.radius_stop_px = 280;
  fan.linear_x_start_px = 20;
  fan.linear_x_stop_px = 180;
  std::vector<std::uint8_t> img(200 * 300, 0);
  for (int x = 0; x < 200; ++x)
    for (int y = 100; y < 104; ++y)
      img[static_cast<std::size_t>(y) * 200 + x] = 200;  // a flat bottom
  EchoFilterParams p = params();
  p.beams = 64;
  p.samples = 281;
  EchoFilter f(fan, p);
  std::vector<Echo> out(kMaxBeams);
  const std::uint32_t n = f.process(img.data(), out.data(), nullptr);
  ASSERT_EQ(n, 64u);
  for (std::uint32_t i = 0; i < n; ++i) EXPECT_NEAR(out[i].range_px, 101.5 - 10.0, 1.0);
}

TEST(EchoFilter, TimeGainCompensationLiftsDeepWeakEchoesOverTheThreshold) {
  const FanGeometry fan = default_sim_fan();
  EchoFilterParams p = params();
  p.noise_k = 0;
  p.threshold_abs = 60;
  const auto img = draw(fan, 0.0, 40.0, false);  // echoes at 40 grey: below the threshold
  std::vector<Echo> out(kMaxBeams);
  EchoFilter plain(fan, p);
  EXPECT_EQ(plain.process(img.data(), out.data(), nullptr), 0u);
  p.tgc_db_per_cm = 2.5;  // echoes lie 4-6.6 cm past radius_start: +10..16 dB, x3.2..6.5
  EchoFilter tgc(fan, p);
  const std::uint32_t n = tgc.process(img.data(), out.data(), nullptr);
  EXPECT_GT(n, 200u);
  for (std::uint32_t i = 0; i < n; ++i)
    EXPECT_NEAR(out[i].range_px, EchoRangeProfile().range_px(out[i].angle_rad), 1.0);
}

// process() walks a beam through a loop specialised for the shipped window (3) without TGC and
// a generic one otherwise: with a TGC so small that every gain rounds to exactly 1 (4096 in
// Q12), the generic walk sees the same values, so both must give the same echoes bit for bit;
// and the specialised walk must find the same echoes as a window of 3 over a speckled frame
// with reverberation, where the noise estimate, runs that fail min_run and the peak's
// neighbours all come into play.
TEST(EchoFilter, SpecialisedBeamWalkMatchesTheGenericOne) {
  const FanGeometry fan = default_sim_fan();
  for (unsigned seed : {1u, 2u, 3u}) {
    const auto img = draw(fan, 30.0, 120.0, /*reverb=*/true, seed);
    EchoFilterParams p = params();
    ASSERT_EQ(p.smooth_window, 3);
    EchoFilter specialised(fan, p, /*allow_simd=*/false);
    p.tgc_db_per_cm = 1e-9;
    EchoFilter generic(fan, p, /*allow_simd=*/false);
    std::vector<Echo> a(kMaxBeams), b(kMaxBeams);
    EchoFrameStats sa, sb;
    const std::uint32_t na = specialised.process(img.data(), a.data(), &sa);
    const std::uint32_t nb = generic.process(img.data(), b.data(), &sb);
    ASSERT_GT(na, 100u) << "seed " << seed;
    ASSERT_EQ(na, nb) << "seed " << seed;
    EXPECT_EQ(sa.threshold, sb.threshold);
    for (std::uint32_t i = 0; i < na; ++i) {
      EXPECT_EQ(a[i].beam, b[i].beam) << i;
      EXPECT_EQ(a[i].range_px, b[i].range_px) << "beam " << a[i].beam;
      EXPECT_EQ(a[i].intensity, b[i].intensity) << "beam " << a[i].beam;
    }
  }
}

// The eight-beam AVX2 walk (where the CPU has AVX2) against the scalar walk on the same
// frames: the same echoes bit for bit, for several windows and run lengths, beams without an
// echo among them (a blank frame region) and a beam count that leaves a part-filled group.
TEST(EchoFilter, EightBeamWalkMatchesTheScalarOne) {
  const FanGeometry fan = default_sim_fan();
  int compared = 0;
  for (int beams : {256, 203})
    for (int window : {1, 3, 5})
      for (int min_run : {1, 2, 3})
        for (unsigned seed : {1u, 2u}) {
          EchoFilterParams p = params();
          p.beams = beams;
          p.smooth_window = window;
          p.min_run = min_run;
          EchoFilter simd(fan, p), scalar(fan, p, /*allow_simd=*/false);
          ASSERT_FALSE(scalar.uses_simd());
          if (!simd.uses_simd()) GTEST_SKIP() << "this CPU has no AVX2: only the scalar walk runs";
          auto img = draw(fan, 30.0, 120.0, /*reverb=*/true, seed);
          // Blank a wedge of the fan: its beams find no echo, so their groups run to the end.
          for (int y = 0; y < fan.image_height; ++y)
            for (int x = 0; x < fan.image_width / 4; ++x)
              img[static_cast<std::size_t>(y) * fan.image_width + x] = 0;
          std::vector<Echo> a(kMaxBeams), b(kMaxBeams);
          const std::uint32_t na = simd.process(img.data(), a.data(), nullptr);
          const std::uint32_t nb = scalar.process(img.data(), b.data(), nullptr);
          ASSERT_EQ(na, nb) << "beams " << beams << " window " << window << " run " << min_run;
          ASSERT_GT(na, 0u) << "beams " << beams << " window " << window << " run " << min_run;
          for (std::uint32_t i = 0; i < na; ++i) {
            ASSERT_EQ(a[i].beam, b[i].beam) << i;
            EXPECT_EQ(a[i].range_px, b[i].range_px) << "beam " << a[i].beam;
            EXPECT_EQ(a[i].intensity, b[i].intensity) << "beam " << a[i].beam;
            EXPECT_EQ(a[i].angle_rad, b[i].angle_rad) << "beam " << a[i].beam;
          }
          ++compared;
        }
  std::printf("[ echo ] %d configurations compared, AVX2 against scalar\n", compared);
}

// The shadow cue (issue #22): a first echo with a brighter one behind it by at least
// look_past_grey did not shadow the beam; the beam keeps the one behind, and it is counted.
// Here the echo behind is the drawn reverberation, 1.2x the first (150 -> 180 grey drawn, about
// 20 levels apart once smoothed); with a larger margin nothing changes. The scalar and eight-beam
// walks agree with the cue on too.
TEST(EchoFilter, ShadowCueLooksPastAnEchoWithABrighterOneBehind) {
  const FanGeometry fan = default_sim_fan();
  const auto img = draw(fan, 0.0, 150.0, /*reverb=*/true);
  const auto second_range = [&fan](double angle) {
    return 2 * EchoRangeProfile().range_px(angle) - fan.radius_start_px;
  };
  EchoFilterParams p = params();
  p.look_past_grey = 12;
  for (bool simd : {false, true}) {
    EchoFilter f(fan, p, simd);
    std::vector<Echo> out(kMaxBeams);
    EchoFrameStats st;
    const std::uint32_t n = f.process(img.data(), out.data(), &st);
    ASSERT_GT(n, 100u);
    // Where the reverberation lies inside the beam's searched range the beam keeps it;
    // elsewhere (past the frame's edge) there is nothing behind and the first stays.
    std::uint32_t behind = 0;
    for (std::uint32_t i = 0; i < n; ++i) {
      float r0, r1;
      ASSERT_TRUE(f.beam_search_range_px(out[i].beam, &r0, &r1));
      const double second = second_range(out[i].angle_rad);
      if (second > r1 - 5 && second < r1 + 5) continue;  // cut by the end: either may win
      const bool inside = second < r1;
      behind += inside;
      EXPECT_NEAR(out[i].range_px, inside ? second : EchoRangeProfile().range_px(out[i].angle_rad),
                  1.0)
          << "beam " << out[i].beam;
    }
    EXPECT_GT(behind, 10u);
    EXPECT_GE(st.looked_past, behind);
    EXPECT_LE(st.looked_past, behind + 10) << "only beams with the brighter echo behind";
  }
  p.look_past_grey = 60;  // more than the levels between them: the first stays
  EchoFilter f(fan, p);
  std::vector<Echo> out(kMaxBeams);
  EchoFrameStats st;
  const std::uint32_t n = f.process(img.data(), out.data(), &st);
  ASSERT_GT(n, 100u);
  EXPECT_EQ(st.looked_past, 0u);
  for (std::uint32_t i = 0; i < n; ++i)
    EXPECT_NEAR(out[i].range_px, EchoRangeProfile().range_px(out[i].angle_rad), 1.0);
  // A bad margin is refused by name.
  p.look_past_grey = -1;
  EXPECT_NE(p.validate().find("echo.look_past_grey"), std::string::npos);
}
