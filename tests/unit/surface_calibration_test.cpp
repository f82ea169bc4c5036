// Calibration from the scan itself (issue #25): the estimator recovers an injected hand-eye
// error and video delay on a short simulated calibration sweep, names what a sweep without tilt
// cannot constrain, refuses poses that never move and a scene without a static surface; the
// snippet it writes is read back by the config; live poses (RTDE) are recorded on a second
// thread; the calibration trajectory tilts about two axes in several directions;
// echosight-calibrate exits 3 naming what is missing.
#include "pipeline/calib/surface_calibration.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <random>
#include <string>

#include "pipeline/apps/source_factory.h"
#include "pipeline/calib/calibration_report.h"
#include "pipeline/calib/sweep_record.h"
#include "pipeline/config/config.h"
#include "pipeline/geometry/angles.h"
#include "pipeline/sim/rtde_robot_sim.h"
#include "pipeline/sim/sim_sources.h"
#include "pipeline/sim/simulation.h"
#include "tests/unit/shell.h"
#include "tests/unit/synthetic_sweep.h"

namespace surface_calibration_test {
namespace {

using namespace echosight;
namespace fs = std::filesystem;

// The injected error: 5 mm and 3 degrees in the bracket, 40 ms of video delay.
// bracket_error false: the 40 ms alone.
Config config_with_injected_error(const std::string& toml_sim_extra, bool bracket_error = true) {
  const std::string dir = testing::TempDir() + "/surface_calib";
  fs::create_directories(dir);
  const std::string path = dir + "/rig.toml";
  std::ofstream(path) << "[sim]\nvideo_delay_s = 0.040\n"
                      << (bracket_error ? "probe_to_flange_error_mm = [2.0, -3.0, 3.4641]\n"
                                          "probe_to_flange_error_deg = [1.5, -1.5, 2.1213]\n"
                                        : "")
                      << toml_sim_extra;
  const ConfigResult cr = load_config(path);
  if (!cr.errors.empty()) throw std::runtime_error(path + ": " + cr.errors.front());
  return cr.config;
}

struct CalibRun {
  SurfaceCalibResult result;
  CalibPrior prior;
  std::shared_ptr<const Simulation> sim;
};

CalibRun calibrate_sim(const Config& cfg, const SurfaceCalibOptions& o = {}) {
  CalibRun run;
  run.sim = Simulation::create(sim_config_for(cfg));
  SimFrameSource frames(run.sim);
  SimPoseSource poses(run.sim);
  const SweepRecord rec = record_sweep(frames, poses, cfg.fan, cfg.echo);
  run.prior.time_offset_s = cfg.sync.time_offset_s;
  run.prior.probe_to_flange = cfg.probe_to_flange;
  run.prior.image_to_probe = cfg.image_to_probe;
  run.result = calibrate_from_surface(rec, run.prior, o);
  return run;
}

TEST(SurfaceCalib, RecoversAnInjectedErrorOnAShortSimulatedSweep) {
  if (ECHOSIGHT_SANITIZER_RUN)
    GTEST_SKIP() << "a figure of a 20 s sweep, held in the plain build; the sanitizers run the "
                    "estimator in the other SurfaceCalib tests";
  const Config cfg = config_with_injected_error(
      "preset = \"calibration\"\n[sim.trajectory]\ncalibration_duration_s = 20\n");
  // The preset is read before the other [sim] keys, so the error and the delay hold.
  ASSERT_EQ(cfg.sim.trajectory.kind, SimTrajectoryConfig::Kind::kCalibration);
  SurfaceCalibOptions o;
  o.estimate[kLogScale] = true;
  const CalibRun run = calibrate_sim(cfg, o);
  const SurfaceCalibResult& r = run.result;
  ASSERT_TRUE(r.reliable) << r.why;
  const Eigen::Isometry3d truth = run.sim->rig().probe_to_flange;
  const double dt_err = r.time_offset_s - (-0.040);
  const double t_err = (r.probe_to_flange.translation() - truth.translation()).norm();
  const double r_err = Eigen::AngleAxisd((truth.inverse() * r.probe_to_flange).linear()).angle();
  std::printf(
      "[ surface calib ] 20 s sweep: time offset error %.3f ms, bracket %.3f mm / %.3f deg, "
      "scale %.5f, thickness %.3f -> %.3f mm\n",
      1e3 * dt_err, 1e3 * t_err, r_err / kDeg, r.scale, 1e3 * r.rms_prior_m, 1e3 * r.rms_m);
  EXPECT_LT(std::fabs(dt_err), 1e-3);
  EXPECT_LT(t_err, 0.3e-3);
  EXPECT_LT(r_err, 0.2 * kDeg);
  EXPECT_NEAR(r.scale, 1.0, 2e-3);
  for (int k = 0; k < kCalibParams; ++k) {
    EXPECT_TRUE(r.constrained[static_cast<std::size_t>(k)]) << calib_param_name(k);
    EXPECT_LT(r.sigma[static_cast<std::size_t>(k)], 1e-2) << calib_param_name(k);
  }
  EXPECT_GT(r.rms_prior_m, 5 * r.rms_m) << "the injected error thickens the bottom";
  EXPECT_TRUE(recalibration_pays(r, run.prior));

  // The snippet is a config the daemon reads, and it holds the estimate.
  const std::string snippet = testing::TempDir() + "/surface_calib/snippet.toml";
  ReportContext ctx;
  std::ofstream(snippet) << calibration_snippet(r, ctx);
  const ConfigResult back = load_config(snippet);
  ASSERT_TRUE(back.errors.empty()) << back.errors.front();
  EXPECT_NEAR(back.config.sync.time_offset_s, r.time_offset_s, 1e-8);
  EXPECT_LT((back.config.probe_to_flange.matrix() - r.probe_to_flange.matrix()).norm(), 1e-7);
  EXPECT_NEAR(back.config.mm_per_px[0], 0.22 * r.scale, 1e-8);
}

TEST(SurfaceCalib, ExactSyntheticSweepGivesTheExactCalibration) {
  // No renderer, no noise: echoes where the fan's rays meet the plane z = 0.
  Eigen::Isometry3d err = Eigen::Isometry3d::Identity();
  err.linear() =
      Eigen::AngleAxisd(3.0 * kDeg, Eigen::Vector3d(1.5, -1.5, 2.1213).normalized()).matrix();
  err.translation() = Eigen::Vector3d(2.0, -3.0, 3.4641) * 1e-3;
  const Eigen::Isometry3d configured = default_sim_probe_to_flange();
  const test::SyntheticSweep s = test::make_synthetic_sweep(configured * err, 0.040);
  CalibPrior prior;
  prior.probe_to_flange = configured;
  prior.image_to_probe = s.image_to_probe;
  SurfaceCalibOptions o;
  o.estimate[kLogScale] = true;
  const SurfaceCalibResult r = calibrate_from_surface(s.record, prior, o);
  ASSERT_TRUE(r.reliable) << r.why;
  const Eigen::Isometry3d e = s.true_probe_to_flange.inverse() * r.probe_to_flange;
  std::printf(
      "[ surface calib ] exact synthetic sweep: time offset error %.2e s, bracket %.2e m / "
      "%.2e rad, scale %.7f, thickness %.2e m\n",
      r.time_offset_s + 0.040, e.translation().norm(), Eigen::AngleAxisd(e.linear()).angle(),
      r.scale, r.rms_m);
  // To the solver's precision (pixels are floats; it stops at a relative gain below 1e-10).
  EXPECT_NEAR(r.time_offset_s, -0.040, 1e-5);
  EXPECT_LT(e.translation().norm(), 1e-5);
  EXPECT_LT(Eigen::AngleAxisd(e.linear()).angle(), 1e-5);
  EXPECT_NEAR(r.scale, 1.0, 1e-4);
  EXPECT_LT(r.rms_m, 1e-6);
  EXPECT_NEAR(r.rms_prior_m, 1.2e-3, 0.8e-3) << "the error thickens the plane";
}

TEST(SurfaceCalib, LivePosesOverRtdeAreReadOnASecondThread) {
  // The robot simulator plays a 5 s calibration sweep in real time over RTDE; the frames come
  // from the simulator on the robot's timeline (the source factory's sim + rtde), rendered
  // ahead of the robot: record_sweep must keep reading poses until they pass the last frame.
  // The bracket exact, the offset alone estimated: what a clock mix-up between the threads
  // would spoil (5 s do not constrain the whole bracket: SurfaceCalib.Recovers... holds that).
  Config cfg = config_with_injected_error(
      "preset = \"calibration\"\n[sim.trajectory]\ncalibration_duration_s = 5\n", false);
  RtdeRobotSimOptions ro;
  ro.sim = Simulation::create(sim_config_for(cfg));
  RtdeRobotSim robot(ro);
  robot.start();
  ASSERT_TRUE(
      set_rtde_pose_source(&cfg, "rtde://127.0.0.1:" + std::to_string(robot.port())).empty());
  Sources src = make_sources(cfg);
  ASSERT_TRUE(src.poses->is_live());
  const SweepRecord rec = record_sweep(*src.frames, *src.poses, cfg.fan, cfg.echo);
  robot.stop();
  ASSERT_GE(rec.frames.size(), 140u);
  ASSERT_FALSE(rec.poses.empty());
  EXPECT_GE(seconds_from_ns(rec.poses.back().t_sample_ns), rec.frames.back().t_s + 0.1)
      << "poses cover the last frame";
  CalibPrior prior;
  prior.time_offset_s = cfg.sync.time_offset_s;
  prior.probe_to_flange = cfg.probe_to_flange;
  prior.image_to_probe = cfg.image_to_probe;
  SurfaceCalibOptions o;
  o.estimate.fill(false);
  o.estimate[kTimeOffset] = true;
  const SurfaceCalibResult r = calibrate_from_surface(rec, prior, o);
  const Eigen::Isometry3d truth = src.simulation->rig().probe_to_flange;
  const double t_err = (r.probe_to_flange.translation() - truth.translation()).norm();
  const double r_err = Eigen::AngleAxisd((truth.inverse() * r.probe_to_flange).linear()).angle();
  std::printf(
      "[ surface calib ] 5 s over RTDE: %s, time offset error %.3f ms, bracket %.3f mm / "
      "%.3f deg\n",
      r.reliable ? "reliable" : r.why.c_str(), 1e3 * (r.time_offset_s + 0.040), 1e3 * t_err,
      r_err / kDeg);
  ASSERT_TRUE(r.reliable) << r.why;
  EXPECT_LT(std::fabs(r.time_offset_s + 0.040), 1e-3);
  EXPECT_EQ(t_err + r_err, 0.0) << "the bracket is not estimated";
}

TEST(SurfaceCalib, SweepWithoutTiltNamesTheParametersItCannotConstrain) {
  // Level passes side by side over a flat bottom: no tilt, no height change.
  const Config cfg = config_with_injected_error(
      "preset = \"flat_bottom\"\n[sim.trajectory]\nkind = \"grid_tilt\"\ngrid_passes = 2\n"
      "tilt_angles_deg = []\npass_length_scale = 0.2\n");
  const CalibRun run = calibrate_sim(cfg);
  const SurfaceCalibResult& r = run.result;
  EXPECT_FALSE(r.reliable);
  EXPECT_NE(r.why.find("the recorded motion cannot constrain"), std::string::npos) << r.why;
  // Motion parallel to the bottom shows no time offset; a level probe cannot tell its own
  // offsets from the bottom's position.
  for (int k : {kTimeOffset, kTx, kTy, kTz}) {
    EXPECT_FALSE(r.constrained[static_cast<std::size_t>(k)]) << calib_param_name(k);
    EXPECT_FALSE(std::isfinite(r.sigma[static_cast<std::size_t>(k)])) << calib_param_name(k);
    EXPECT_NE(r.why.find(calib_param_name(k)), std::string::npos) << r.why;
  }
  bool tilt_advice = false;
  for (const std::string& a : r.advice) tilt_advice |= a.find("tilt") != std::string::npos;
  EXPECT_TRUE(tilt_advice) << "the advice asks for tilts";
  // Nothing unconstrained is returned as an estimate: those stay at the configured values.
  EXPECT_EQ(r.time_offset_s, cfg.sync.time_offset_s);
  EXPECT_EQ(r.probe_to_flange.translation(), cfg.probe_to_flange.translation());
}

TEST(SurfaceCalib, PosesThatNeverMoveAreRefused) {
  Config cfg = load_config("").config;
  cfg.sim = flat_bottom_sim_config();
  cfg.sim.trajectory.vertical_amplitude_m = 0;
  cfg.sim.trajectory.vertical_duration_s = 2;
  const CalibRun run = calibrate_sim(cfg);
  EXPECT_FALSE(run.result.reliable);
  EXPECT_NE(run.result.why.find("the poses never move"), std::string::npos) << run.result.why;
}

TEST(SurfaceCalib, ASceneWithoutAStaticSurfaceIsRefused) {
  // Poses that sweep and tilt, echoes scattered at random over the fan: nothing coincides.
  SweepRecord rec;
  std::mt19937 rng(7);
  std::uniform_real_distribution<float> ux(200, 620), uy(150, 550);
  // 10 s of frames; 3.3 s under the sanitizers (the search over 12 000 scattered echoes took
  // 13 s there), still 4000 echoes that coincide nowhere.
  const int frames = ECHOSIGHT_SANITIZER_RUN ? 100 : 300;
  for (int i = 0; i < frames; ++i) {
    const double t = i / 30.0;
    RecordedFrame f;
    f.t_s = t;
    for (int e = 0; e < 40; ++e) f.echo.emplace_back(ux(rng), uy(rng));
    rec.frames.push_back(f);
  }
  for (int i = 0; i < 1300; ++i) {
    const double t = i / 125.0 - 0.2;
    PoseSample p;
    p.t_sample_ns = static_cast<TimeNs>(std::llround(t * 1e9));
    const Eigen::Quaterniond q(
        Eigen::AngleAxisd(0.2 * std::sin(t), Eigen::Vector3d::UnitX()) *
        Eigen::AngleAxisd(0.2 * std::cos(0.7 * t), Eigen::Vector3d::UnitY()));
    p.position_m[0] = 0.3 + 0.05 * std::sin(0.5 * t);
    p.position_m[1] = 0.2;
    p.position_m[2] = 0.2 + 0.01 * std::sin(1.3 * t);
    p.orientation_xyzw[0] = q.x();
    p.orientation_xyzw[1] = q.y();
    p.orientation_xyzw[2] = q.z();
    p.orientation_xyzw[3] = q.w();
    rec.poses.push_back(p);
  }
  CalibPrior prior;
  prior.image_to_probe = image_to_probe_from_fan(default_sim_fan(), 0.22, 0.22);
  const SurfaceCalibResult r = calibrate_from_surface(rec, prior);
  EXPECT_FALSE(r.reliable);
  EXPECT_NE(r.why.find("no static surface"), std::string::npos) << r.why;
  // Frames without echoes: no surface either.
  for (RecordedFrame& f : rec.frames) f.echo.clear();
  const SurfaceCalibResult none = calibrate_from_surface(rec, prior);
  EXPECT_FALSE(none.reliable);
  EXPECT_NE(none.why.find("no static surface"), std::string::npos) << none.why;
}

TEST(SurfaceCalib, CalibrationTrajectoryTiltsAboutTwoAxesInSeveralDirections) {
  const auto sim = Simulation::create(calibration_sim_config());
  const Trajectory& tr = sim->trajectory();
  EXPECT_NEAR(tr.duration_s(), 60.0, 1e-9);
  double max_in_plane = 0, max_out_of_plane = 0, zmin = 1e9, zmax = -1e9;
  double yaw_min = 1e9, yaw_max = -1e9;
  Eigen::Vector3d prev = tr.probe_to_base(0).translation();
  double max_step = 0;
  for (double t = 0; t <= tr.duration_s(); t += 0.01) {
    const Eigen::Isometry3d p = tr.probe_to_base(t);
    // The tilt in the image plane lifts probe x (lateral) out of the horizontal, the tilt out
    // of it probe y (elevation).
    const Eigen::Vector3d ex = p.linear().col(0), ey = p.linear().col(1);
    max_in_plane = std::max(max_in_plane, std::fabs(std::asin(std::clamp(ex.z(), -1.0, 1.0))));
    max_out_of_plane =
        std::max(max_out_of_plane, std::fabs(std::asin(std::clamp(ey.z(), -1.0, 1.0))));
    zmin = std::min(zmin, p.translation().z());
    zmax = std::max(zmax, p.translation().z());
    const double yaw = std::atan2(ey.y(), ey.x());
    yaw_min = std::min(yaw_min, yaw);
    yaw_max = std::max(yaw_max, yaw);
    max_step = std::max(max_step, (p.translation() - prev).norm());
    prev = p.translation();
  }
  EXPECT_GT(max_in_plane / kDeg, 12.0);
  EXPECT_GT(max_out_of_plane / kDeg, 12.0);
  EXPECT_LT(std::max(max_in_plane, max_out_of_plane) / kDeg, 16.0);
  EXPECT_GT(zmax - zmin, 0.015);
  EXPECT_GT((yaw_max - yaw_min) / kDeg, 120.0) << "passes in several directions";
  EXPECT_LT(max_step, 0.001) << "continuous (under 1 mm per 10 ms)";
}

TEST(SurfaceCalib, ConfigKeysAreReadAndBadOnesNamed) {
  const std::string dir = testing::TempDir() + "/surface_calib";
  fs::create_directories(dir);
  const std::string good = dir + "/good.toml", bad = dir + "/bad.toml";
  std::ofstream(good) << "[sim]\npreset = \"calibration\"\nprobe_to_flange_error_mm = [0, 0, 5]\n"
                         "[sim.trajectory]\ncalibration_tilt_deg = 10\ncalibration_passes = 2\n";
  const ConfigResult g = load_config(good);
  ASSERT_TRUE(g.errors.empty()) << g.errors.front();
  EXPECT_EQ(g.config.sim.trajectory.kind, SimTrajectoryConfig::Kind::kCalibration);
  EXPECT_EQ(g.config.sim.trajectory.calibration_passes, 2);
  EXPECT_NEAR((sim_config_for(g.config).probe_to_flange.translation() -
               g.config.probe_to_flange.translation())
                  .norm(),
              0.005, 1e-12);
  // sim.probe_to_flange: the simulated rig's own bracket, the error applied to it.
  std::ofstream(good) << "[sim]\nprobe_to_flange = [1, 0, 0, 0.01, 0, 1, 0, 0, 0, 0, 1, 0.1, 0, 0, "
                         "0, 1]\nprobe_to_flange_error_mm = [0, 0, 5]\n";
  const ConfigResult own = load_config(good);
  ASSERT_TRUE(own.errors.empty()) << own.errors.front();
  EXPECT_LT(
      (sim_config_for(own.config).probe_to_flange.translation() - Eigen::Vector3d(0.01, 0, 0.105))
          .norm(),
      1e-12);
  // The shipped example of a rig with the error.
  const ConfigResult ex = load_config(std::string(ECHOSIGHT_SOURCE_DIR) +
                                      "/systemd/examples/sim-calibration-error.toml");
  ASSERT_TRUE(ex.errors.empty()) << ex.errors.front();
  const Eigen::Isometry3d e = ex.config.sim.probe_to_flange_error;
  EXPECT_NEAR(e.translation().norm(), 0.005, 1e-6);
  EXPECT_NEAR(Eigen::AngleAxisd(e.linear()).angle() / kDeg, 3.0, 1e-4);
  EXPECT_NEAR(ex.config.sim.video_delay_s, 0.040, 1e-12);
  std::ofstream(bad) << "[sim]\nprobe_to_flange_error_deg = [90, 0, 0]\n"
                        "[sim.trajectory]\ncalibration_tilt_deg = 50\n";
  const ConfigResult b = load_config(bad);
  std::string all;
  for (const std::string& e : b.errors) all += e + "\n";
  EXPECT_NE(all.find("sim.probe_to_flange_error_deg"), std::string::npos) << all;
  EXPECT_NE(all.find("calibration_tilt_deg"), std::string::npos) << all;
}

// The tool as a user runs it: exit 3 and what is missing, 4 from --check on a rig that is off,
// 2 for a bad --params.
TEST(CalibrateTool, BadInputExitsWith3AndNamesWhatIsMissing) {
  if (ECHOSIGHT_SANITIZER_RUN)
    GTEST_SKIP() << "starts a tool, and the sanitizer builds build no tools (docs/testing.md)";
  const std::string tool =
      fs::path(ECHOSIGHTD_PATH).parent_path().string() + "/echosight-calibrate";
  const std::string dir = testing::TempDir() + "/calibrate_tool";
  fs::create_directories(dir);
  std::ofstream(dir + "/still.toml") << "[sim]\npreset = \"flat_bottom\"\n[sim.trajectory]\n"
                                        "vertical_amplitude_m = 0.0\nvertical_duration_s = 2.0\n";
  const auto still =
      test::run_shell(tool + " -q --config " + dir + "/still.toml --write " + dir + "/out.toml");
  EXPECT_EQ(still.code, 3) << still.output;
  EXPECT_NE(still.output.find("NOT RELIABLE: the poses never move"), std::string::npos)
      << still.output;
  EXPECT_FALSE(fs::exists(dir + "/out.toml")) << "no snippet from an unreliable sweep";
  std::ofstream(dir + "/level.toml")
      << "[sim]\npreset = \"flat_bottom\"\n[sim.trajectory]\nkind = \"grid_tilt\"\n"
         "grid_passes = 1\ntilt_angles_deg = []\npass_length_scale = 0.3\n";
  const auto level = test::run_shell(tool + " -q --config " + dir + "/level.toml");
  EXPECT_EQ(level.code, 3) << level.output;
  EXPECT_NE(level.output.find("the recorded motion cannot constrain"), std::string::npos)
      << level.output;
  EXPECT_NE(level.output.find("to constrain time_offset: move the probe up and down"),
            std::string::npos)
      << level.output;
  // A rig with the injected error: --check says recalibrate (4), --write the snippet.
  std::ofstream(dir + "/off.toml") << "[sim]\npreset = \"calibration\"\nvideo_delay_s = 0.040\n"
                                      "probe_to_flange_error_mm = [2.0, -3.0, 3.4641]\n"
                                      "probe_to_flange_error_deg = [1.5, -1.5, 2.1213]\n"
                                      "[sim.trajectory]\ncalibration_duration_s = 12\n";
  const auto off = test::run_shell(tool + " -q --check --config " + dir + "/off.toml --write " +
                                   dir + "/snippet.toml");
  EXPECT_EQ(off.code, 4) << off.output;
  EXPECT_NE(off.output.find("check: RECALIBRATE"), std::string::npos) << off.output;
  const ConfigResult snippet = load_config(dir + "/snippet.toml");
  ASSERT_TRUE(snippet.errors.empty()) << off.output;
  EXPECT_NEAR(snippet.config.sync.time_offset_s, -0.040, 1e-3);
  const auto usage = test::run_shell(tool + " --params tx,bogus");
  EXPECT_EQ(usage.code, 2) << usage.output;
  EXPECT_NE(usage.output.find("unknown parameter \"bogus\""), std::string::npos) << usage.output;
  const auto missing = test::run_shell(tool + " --config " + dir + "/nonexistent.toml");
  EXPECT_NE(missing.code, 0) << missing.output;
}

}  // namespace
}  // namespace surface_calibration_test
