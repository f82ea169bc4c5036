// The live calibration health figure (issue #25 item 3, docs/calibration.md "Live health"): the
// monitor on synthetic passes over a plane, and the pipeline on a short simulated scan with and
// without a knock of the probe holder.
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <limits>
#include <string>
#include <thread>
#include <vector>

#include "pipeline/apps/source_factory.h"
#include "pipeline/config/config.h"
#include "pipeline/graph/pipeline.h"
#include "pipeline/health/surface_health.h"

using namespace echosight;

namespace {

// A tilted plane z = 0.03 + 0.05 x + 0.02 y (base frame, metres): its unit normal.
double plane_z(double x, double y) { return 0.03 + 0.05 * x + 0.02 * y; }
double normal_z() { return 1.0 / std::sqrt(1.0 + 0.05 * 0.05 + 0.02 * 0.02); }

// A deterministic +-0.1 mm jitter.
struct Jitter {
  std::uint64_t s = 12345;
  double next() {
    s = s * 6364136223846793005ULL + 1442695040888963407ULL;
    return (static_cast<double>(s >> 11) / 9007199254740992.0 - 0.5) * 2e-4;
  }
};

struct SyntheticScan {
  explicit SyntheticScan(SurfaceHealthMonitor* monitor) : m(monitor) {}
  SurfaceHealthMonitor* m;
  TimeNs t = 1'000'000'000;
  Jitter j;
  // One pass: the flange moves along x from x0 to x1 at y_flange, 1 mm per frame; each frame
  // sees a line of the plane across y in [y0, y1) (1 mm apart), shifted by dz along base z.
  void pass(double x0, double x1, double y0, double y1, double dz) {
    const int frames = static_cast<int>(std::lround(std::fabs(x1 - x0) / 0.001));
    for (int f = 0; f <= frames; ++f) {
      const double x = x0 + (x1 - x0) * f / frames;
      FrameHeader h;
      h.t_capture_ns = t;
      h.tracked_to_base_position_m[0] = x;
      h.tracked_to_base_position_m[1] = 0.5 * (y0 + y1);
      h.tracked_to_base_position_m[2] = 0.15;
      PointXYZI pts[kMaxBeams];
      std::uint32_t n = 0;
      for (double y = y0; y < y1 - 1e-9 && n < kMaxBeams; y += 0.001) {
        pts[n].x = static_cast<float>(x);
        pts[n].y = static_cast<float>(y);
        pts[n].z = static_cast<float>(plane_z(x, y) + dz + j.next());
        ++n;
      }
      m->add_frame(h, pts, n);
      t += 33'333'333;
    }
  }
};

CalibHealthParams test_params() {
  CalibHealthParams p;
  p.baseline_figures = 1;
  return p;
}

}  // namespace

TEST(CalibHealth, TwoPassesOverAPlaneAgree) {
  SurfaceHealthMonitor m(test_params());
  SyntheticScan s(&m);
  s.pass(0.0, 0.1, 0.0, 0.1, 0);
  EXPECT_EQ(m.figure().state, CalibHealthState::kUnknown);
  s.pass(0.1, 0.0, 0.0, 0.1, 0);  // back: the reversal ends the first pass
  m.end_pass(s.t);
  const CalibHealthFigure& f = m.figure();
  EXPECT_EQ(f.passes, 2u);
  EXPECT_EQ(f.evaluations, 1u);
  EXPECT_EQ(f.state, CalibHealthState::kOk) << f.reason;
  EXPECT_STREQ(f.reason, "");
  EXPECT_GE(f.cells_compared, 80u);
  EXPECT_LT(f.residual_mm, 0.15);
  EXPECT_GT(f.thickness_mm, 0.0);
  EXPECT_LT(f.thickness_mm, 0.15) << "the jitter is +-0.1 mm";
  EXPECT_NEAR(f.baseline_mm, f.residual_mm, 1e-12);
  EXPECT_EQ(f.points_bad, 0u);
}

TEST(CalibHealth, APassShiftedBy2mmReads2mmAndDrifts) {
  SurfaceHealthMonitor m(test_params());
  SyntheticScan s(&m);
  s.pass(0.0, 0.1, 0.0, 0.1, 0);
  s.pass(0.1, 0.0, 0.0, 0.1, 0);
  s.pass(0.0, 0.1, 0.0, 0.1, 0.002);  // the holder knocked: everything 2 mm higher
  m.end_pass(s.t);
  const CalibHealthFigure& f = m.figure();
  EXPECT_EQ(f.passes, 3u);
  EXPECT_EQ(f.evaluations, 2u);
  EXPECT_NEAR(f.residual_mm, 2.0 * normal_z(), 0.2);
  EXPECT_EQ(f.state, CalibHealthState::kDrift);
  EXPECT_TRUE(f.drifting);
  EXPECT_GT(f.ratio, 3.0) << "2 mm over the 0.5 mm floor";
  EXPECT_EQ(f.drift_evaluations, 1u);
  EXPECT_GT(f.first_drift_capture_ns, 0);
  // Two more passes that agree with the shifted one: the last figure recovers, the state holds.
  s.pass(0.1, 0.0, 0.0, 0.1, 0.002);
  s.pass(0.0, 0.1, 0.0, 0.1, 0.002);
  m.end_pass(s.t);
  EXPECT_EQ(m.figure().state, CalibHealthState::kDrift) << "drift latches for the run";
  EXPECT_GE(m.figure().peak_ratio, f.ratio);
}

TEST(CalibHealth, ABaselineFromTheConfigSetsTheRatio) {
  CalibHealthParams p;
  p.baseline_mm = 1.0;
  SurfaceHealthMonitor m(p);
  SyntheticScan s(&m);
  s.pass(0.0, 0.1, 0.0, 0.1, 0);
  s.pass(0.1, 0.0, 0.0, 0.1, 0.0015);
  m.end_pass(s.t);
  const CalibHealthFigure& f = m.figure();
  EXPECT_EQ(f.baseline_mm, 1.0);
  EXPECT_NEAR(f.ratio, f.residual_mm, 1e-12);
  EXPECT_NEAR(f.residual_mm, 1.5, 0.2);
  EXPECT_EQ(f.state, CalibHealthState::kOk) << "1.5 mm is within 2 x the 1 mm baseline";
}

TEST(CalibHealth, PassesThatDoNotOverlapAreUnknownWithAReason) {
  SurfaceHealthMonitor m(test_params());
  EXPECT_EQ(m.figure().state, CalibHealthState::kUnknown);
  EXPECT_NE(std::string(m.figure().reason).find("no pass"), std::string::npos);
  SyntheticScan s(&m);
  s.pass(0.0, 0.1, 0.0, 0.1, 0);
  s.pass(0.1, 0.0, 0.3, 0.4, 0);  // a strip 20 cm away
  m.end_pass(s.t);
  const CalibHealthFigure& f = m.figure();
  EXPECT_EQ(f.state, CalibHealthState::kUnknown);
  EXPECT_EQ(f.evaluations, 0u);
  EXPECT_EQ(f.passes_not_compared, f.passes) << "the sideways jump is a pass of its own";
  EXPECT_NE(std::string(f.reason).find("too few cells"), std::string::npos) << f.reason;
}

TEST(CalibHealth, AFirstFigureWaitsForTheBaseline) {
  SurfaceHealthMonitor m(CalibHealthParams{});  // baseline_figures 2
  SyntheticScan s(&m);
  s.pass(0.0, 0.1, 0.0, 0.1, 0);
  s.pass(0.1, 0.0, 0.0, 0.1, 0);
  s.pass(0.0, 0.1, 0.0, 0.1, 0);  // its start ends the second pass: the first figure
  EXPECT_EQ(m.figure().evaluations, 1u);
  EXPECT_EQ(m.figure().state, CalibHealthState::kUnknown);
  EXPECT_NE(std::string(m.figure().reason).find("baseline"), std::string::npos);
  m.end_pass(s.t);
  EXPECT_EQ(m.figure().state, CalibHealthState::kOk) << m.figure().reason;
  EXPECT_GT(m.figure().baseline_mm, 0.0);
}

TEST(CalibHealth, BadPointsAreCountedNeverUsed) {
  CalibHealthParams p = test_params();
  p.max_cells = 16;
  SurfaceHealthMonitor m(p);
  const float nan = std::numeric_limits<float>::quiet_NaN();
  const float inf = std::numeric_limits<float>::infinity();
  FrameHeader h;
  h.t_capture_ns = 1;
  PointXYZI pts[6];
  pts[0] = {nan, 0, 0, 1, 0};
  pts[1] = {0, inf, 0, 1, 0};
  pts[2] = {0, 0, -inf, 1, 0};
  pts[3] = {3e38f, 0, 0, 1, 0};  // a cell number past int32
  pts[4] = {0.001f, 0.001f, 0.02f, 1, 0};
  pts[5] = {0.5f, 0.5f, 0.02f, 1, 0};
  m.add_frame(h, pts, 6);
  EXPECT_EQ(m.figure().points_bad, 4u);
  EXPECT_EQ(m.figure().points_used, 2u);
  // A pose that is not finite: the pass logic skips the frame, its points still count.
  h.tracked_to_base_position_m[0] = std::numeric_limits<double>::quiet_NaN();
  m.add_frame(h, pts + 4, 1);
  EXPECT_EQ(m.figure().points_used, 3u);
  // The grid full (16 cells): the points of further cells are counted outside.
  PointXYZI many[64];
  for (int i = 0; i < 64; ++i) many[i] = {0.02f * static_cast<float>(i), 0.2f, 0.02f, 1, 0};
  m.add_frame(h, many, 64);
  EXPECT_GT(m.figure().points_outside, 40u);
  m.end_pass(2);
  EXPECT_EQ(m.figure().state, CalibHealthState::kUnknown);
}

// The pipeline on the default simulated scene, four level passes 2 cm apart (10 s of scan),
// unpaced: the health tap is lossless, so the figures are the same in every run (measured:
// residual 0.16 mm, baseline 0.13 mm, peak ratio 0.33 without the knock; 1.59 mm, peak ratio
// 3.19 with it).
namespace {

Config health_scan_config() {
  ConfigResult cr = load_config("");
  EXPECT_TRUE(cr.errors.empty());
  Config cfg = cr.config;
  cfg.run.realtime_playback = false;
  SimTrajectoryConfig& t = cfg.sim.trajectory;
  t.grid_passes = 4;
  t.grid_pass_spacing_m = 0.02;
  t.tilt_angles_deg.clear();
  t.pass_length_scale = 0.3;
  t.sweep_speed_mps = 0.05;
  // A sixth of the rendering (15 frames/s, one elevation ray), so the two scans take seconds
  // under ASan too; the same verdicts as the full rate.
  cfg.sim.fps = 15;
  cfg.sim.render.elevation_rays = 1;
  return cfg;
}

CalibHealthFigure run_health(const Config& cfg, std::string* summary) {
  Sources src = make_sources(cfg);
  Pipeline p(cfg, std::move(src.frames), std::move(src.poses), /*pace=*/false, false);
  p.start();
  while (!p.finished()) std::this_thread::sleep_for(std::chrono::milliseconds(20));
  p.join();
  EXPECT_NE(p.calib_health(), nullptr);
  *summary = p.summary_json(0, "");
  return p.calib_health()->figure();
}

}  // namespace

TEST(CalibHealthPipeline, TheDefaultScanIsOkAndAKnockMidScanIsDrift) {
  std::string summary;
  const Config cfg = health_scan_config();
  const CalibHealthFigure ok = run_health(cfg, &summary);
  EXPECT_EQ(ok.state, CalibHealthState::kOk) << ok.reason;
  EXPECT_GE(ok.evaluations, 3u);
  EXPECT_GE(ok.cells_compared, 20u);
  EXPECT_GT(ok.baseline_mm, 0.0);
  EXPECT_LT(ok.peak_ratio, 1.5);
  EXPECT_EQ(ok.batches_missed, 0u) << "lossless in an unpaced run";
  EXPECT_EQ(ok.points_bad, 0u);
  EXPECT_NE(summary.find("\"calib_health\""), std::string::npos);
  EXPECT_NE(summary.find("\"state\": \"ok\""), std::string::npos) << summary;

  // The holder knocked between the third and the fourth pass: 3 mm, 2 degrees.
  Config knocked = cfg;
  knocked.sim.probe_knock_at_s = 7.8;
  knocked.sim.probe_knock.translation() = 1e-3 * Eigen::Vector3d(1.5, 1.5, 2.1213);
  knocked.sim.probe_knock.linear() =
      Eigen::AngleAxisd(2.0 * 3.14159265358979323846 / 180.0, Eigen::Vector3d(1, -1, 1.4142) / 2)
          .toRotationMatrix();
  const CalibHealthFigure drift = run_health(knocked, &summary);
  EXPECT_EQ(drift.state, CalibHealthState::kDrift);
  EXPECT_GE(drift.drift_evaluations, 1u);
  EXPECT_NEAR(drift.baseline_mm, ok.baseline_mm, 1e-9) << "the same scan up to the knock";
  EXPECT_GT(drift.residual_mm, 2.5 * ok.baseline_mm);
  EXPECT_GT(drift.peak_ratio, 2.5);
  EXPECT_NE(summary.find("\"state\": \"drift\""), std::string::npos) << summary;
}

TEST(CalibHealthPipeline, OffMeansNoThreadAndSaysSo) {
  Config cfg = health_scan_config();
  cfg.calib_health.enabled = false;
  cfg.sim.trajectory.grid_passes = 1;
  cfg.sim.trajectory.pass_length_scale = 0.1;
  Sources src = make_sources(cfg);
  Pipeline p(cfg, std::move(src.frames), std::move(src.poses), false, false);
  EXPECT_EQ(p.calib_health(), nullptr);
  EXPECT_EQ(p.find_stage("health"), nullptr);
  p.start();
  p.join();
  EXPECT_NE(p.summary_json(0, "").find("\"enabled\": false"), std::string::npos);
}

// Broken [calib_health] values and a broken simulated knock are refused, each naming its key.
TEST(CalibHealth, BadConfigKeysAreNamed) {
  const std::string path = "/tmp/es_calib_health_bad.toml";
  {
    std::FILE* f = std::fopen(path.c_str(), "w");
    ASSERT_NE(f, nullptr);
    std::fputs(
        "[calib_health]\ncell_m = 0\npasses = 1\ntrim = 0.95\nbaseline_mm = -1\n"
        "turn_dg = 30\n[sim]\nprobe_knock_at_s = 2.0\nprobe_knock_mm = [0, 0, 500]\n"
        "probe_knock_deg = [90, 0, 0]\n",
        f);
    std::fclose(f);
  }
  const ConfigResult bad = load_config(path);
  std::string all;
  for (const auto& e : bad.errors) all += e + "\n";
  for (const char* key : {"calib_health.cell_m", "calib_health.passes", "calib_health.trim",
                          "calib_health.baseline_mm", "did you mean calib_health.turn_deg",
                          "sim.probe_knock_mm", "sim.probe_knock_deg"})
    EXPECT_NE(all.find(key), std::string::npos) << key << " not named in\n" << all;
  std::remove(path.c_str());
}
