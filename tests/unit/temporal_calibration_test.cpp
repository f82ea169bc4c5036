// Temporal calibration (issue 3): the bottom-line detector on a drawn line, the lag search on
// synthetic signals with a known lag, and the whole method on the simulated flat-bottom scan with
// a known video delay (error <= 2 ms), plus the real PLUS recording (reports, must not crash).
#include "pipeline/eval/temporal_calibration.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <vector>

#include "pipeline/eval/temporal_signals.h"
#include "pipeline/sim/simulation.h"

using namespace echosight;

TEST(TemporalCalib, DetectsADrawnLineAtItsDistance) {
  const FanGeometry fan = default_sim_fan();
  std::vector<std::uint8_t> img(static_cast<std::size_t>(fan.image_width) * fan.image_height, 5);
  // A horizontal band 3 px thick centred at row 300 (the apex is at y = -20: distance 320 px).
  for (int y = 299; y <= 301; ++y)
    for (int x = 0; x < fan.image_width; ++x)
      img[static_cast<std::size_t>(y) * fan.image_width + x] = 220;
  double d = 0;
  ASSERT_TRUE(detect_bottom_line(img.data(), fan.image_width, fan.image_height, fan, {}, &d));
  EXPECT_NEAR(d, 320.0, 0.3);
  // An empty image has no line.
  std::vector<std::uint8_t> dark(img.size(), 5);
  EXPECT_FALSE(detect_bottom_line(dark.data(), fan.image_width, fan.image_height, fan, {}, &d));
}

TEST(TemporalCalib, FindsAKnownLagInSyntheticSignals) {
  // Video at 30 Hz sees the height at t - 0.0437 (a 43.7 ms latency) as a line distance that grows
  // as the probe rises (sign flip on purpose); poses at 125 Hz.
  TemporalSignals s;
  auto height = [](double t) { return 0.01 * std::cos(3.1 * t) + 0.003 * std::sin(7.3 * t); };
  for (int k = 0; k < 300; ++k) {
    const double t = k / 30.0;
    s.video_t_s.push_back(t);
    s.video.push_back(300 - 4500 * height(t - 0.0437));
  }
  for (int k = 0; k < 1300; ++k) {
    const double t = k / 125.0 - 0.2;
    s.pose_t_s.push_back(t);
    s.pose_position.emplace_back(0.1, 0.2, 0.1 + height(t));
  }
  const TemporalCalibResult r = estimate_time_offset(s);
  EXPECT_NEAR(r.offset_s, -0.0437, 2e-4);
  EXPECT_GT(r.correlation, 0.999);
  EXPECT_TRUE(r.reliable) << r.why;
  // No motion: a clear error.
  TemporalSignals still = s;
  for (auto& p : still.pose_position) p = Eigen::Vector3d(0.1, 0.2, 0.1);
  EXPECT_THROW(estimate_time_offset(still), std::invalid_argument);
}

TEST(TemporalCalib, SimulatedFlatBottomScanGivesTheDelayWithin2ms) {
  for (double delay : {0.050, -0.020}) {
    SimConfig c = flat_bottom_sim_config();
    c.video_delay_s = delay;
    c.trajectory.vertical_duration_s = ECHOSIGHT_SANITIZER_RUN ? 3.0 : 6.0;
    const auto sim = Simulation::create(c);
    const TemporalSignals s = temporal_signals_from_sim(sim);
    EXPECT_GE(s.video.size(), sim->frame_count() - 2) << "the bed line is found in every frame";
    const TemporalCalibResult r = estimate_time_offset(s);
    std::printf(
        "[ temporal calib ] delay %.1f ms: found offset %.3f ms (error %.3f ms), "
        "correlation %.5f\n",
        1e3 * delay, 1e3 * r.offset_s, 1e3 * (r.offset_s + delay), r.correlation);
    EXPECT_NEAR(r.offset_s, -delay, 2e-3);
    EXPECT_TRUE(r.reliable) << r.why;
  }
}

TEST(TemporalCalib, RealPlusRecordingIsReadAndJudged) {
  const std::string path = std::string(ECHOSIGHT_DATA_DIR) + "/plus/NwirePhantomFreehand.igs.mha";
  if (!std::filesystem::exists(path)) GTEST_SKIP() << path << " not present";
  MhaPoseOptions po;
  const TemporalSignals s = temporal_signals_from_mha(path, linear_fan_for(820, 616), po);
  EXPECT_EQ(s.pose_t_s.size(), 97u);
  const TemporalCalibResult r = estimate_time_offset(s);
  std::printf("[ temporal calib ] NwirePhantomFreehand: offset %.4f s, correlation %.3f, %s\n",
              r.offset_s, r.correlation, r.reliable ? "reliable" : r.why.c_str());
  // An N-wire phantom scan is not a flat-bottom sweep: the tool must say it cannot trust it.
  EXPECT_FALSE(r.reliable);
}
