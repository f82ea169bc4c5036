// Simulator motion (issue 3): trajectory kinds (grid + tilt, tilt only, freehand, vertical), the
// freehand wander's limits, smoothness, speed and seeding, the arm speed of the passes, the pose
// rate (125 Hz CB3, 500 Hz e-Series), the capture latency (video_delay_s) and dropped frames
// (seeded, in bursts, visible as gaps in the frame numbers and in the grabber's source_gaps).
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <memory>
#include <vector>

#include "pipeline/apps/source_factory.h"
#include "pipeline/config/config.h"
#include "pipeline/geometry/angles.h"
#include "pipeline/geometry/rigid.h"
#include "pipeline/graph/pipeline.h"
#include "pipeline/sim/sim_sources.h"
#include "pipeline/sim/simulation.h"

using namespace echosight;

namespace {

using Kind = SimTrajectoryConfig::Kind;

int count_passes(const Trajectory& tr, const char* prefix) {
  int n = 0;
  for (const Trajectory::Segment& s : tr.segments())
    n += s.kind == Trajectory::Segment::Kind::kPass &&
         s.name.compare(0, std::strlen(prefix), prefix) == 0;
  return n;
}

SimConfig freehand(std::uint64_t seed) {
  SimConfig c;
  c.seed = seed;
  c.trajectory.kind = Kind::kFreehand;
  c.trajectory.freehand_duration_s = 30.0;
  return c;
}

// Beam tilt from straight down (angle between probe z and base -z).
double tilt_of(const Eigen::Isometry3d& p) {
  return std::acos(std::clamp(-p.linear().col(2).z(), -1.0, 1.0));
}

}  // namespace

TEST(SimMotion, TiltOnlyKindHasOnlyTheTiltedPasses) {
  SimConfig c;
  c.trajectory.kind = Kind::kTiltOnly;
  const auto sim = Simulation::create(c);
  EXPECT_EQ(count_passes(sim->trajectory(), "grid"), 0);
  EXPECT_EQ(count_passes(sim->trajectory(), "tilt"), 4);
  const auto def = Simulation::create(SimConfig{});
  EXPECT_EQ(count_passes(def->trajectory(), "grid"), 3);
  EXPECT_LT(sim->duration_s(), def->duration_s());
  // Every pass of a tilt-only scan leans by 25 degrees.
  for (const Trajectory::Segment& s : sim->trajectory().segments())
    if (s.kind == Trajectory::Segment::Kind::kPass) {
      const double tilt = tilt_of(sim->trajectory().probe_to_base(s.t0 + 0.5 * s.duration));
      EXPECT_NEAR(tilt / kDeg, 25.0, 1e-6) << s.name;
    }
  c.trajectory.tilt_angles_deg.clear();
  EXPECT_NE(c.validate().find("tilt_only"), std::string::npos);
}

TEST(SimMotion, PassesRunAtTheConfiguredArmSpeed) {
  for (double v : {0.015, 0.030, 0.060}) {
    SimConfig c;
    c.trajectory.sweep_speed_mps = v;
    const auto sim = Simulation::create(c);
    const Trajectory::Segment& s = sim->trajectory().segments().front();  // grid 1/3
    const double tm = s.t0 + 0.5 * s.duration, dt = 0.01;
    const double speed = (sim->trajectory().probe_to_base(tm + dt).translation() -
                          sim->trajectory().probe_to_base(tm).translation())
                             .norm() /
                         dt;
    EXPECT_NEAR(speed, v, 1e-6 * v) << "cruise speed";
  }
}

TEST(SimMotion, FreehandStaysWithinItsLimitsAndIsSmooth) {
  const auto sim = Simulation::create(freehand(7));
  const Trajectory& tr = sim->trajectory();
  const SimTrajectoryConfig& tc = sim->config().trajectory;
  const Eigen::AlignedBox3d box = sim->scene().objects_box();
  ASSERT_EQ(tr.segments().size(), 1u);
  EXPECT_DOUBLE_EQ(tr.duration_s(), 30.0);
  double path = 0, max_tilt = 0, min_z = 1, max_z = 0, max_step = 0, max_rot = 0;
  double max_accel = 0;
  Eigen::Isometry3d prev = tr.probe_to_base(0);
  Eigen::Vector3d prev_v = Eigen::Vector3d::Zero();
  const double dt = 1e-3;
  for (double t = dt; t <= tr.duration_s(); t += dt) {
    const Eigen::Isometry3d p = tr.probe_to_base(t);
    const Eigen::Vector3d x = p.translation();
    EXPECT_GE(x.x(), box.min().x() - tc.freehand_margin_m - 1e-9);
    EXPECT_LE(x.x(), box.max().x() + tc.freehand_margin_m + 1e-9);
    EXPECT_GE(x.y(), box.min().y() - tc.freehand_margin_m - 1e-9);
    EXPECT_LE(x.y(), box.max().y() + tc.freehand_margin_m + 1e-9);
    min_z = std::min(min_z, x.z());
    max_z = std::max(max_z, x.z());
    max_tilt = std::max(max_tilt, tilt_of(p));
    const Eigen::Vector3d v = (x - prev.translation()) / dt;
    path += v.norm() * dt;
    max_step = std::max(max_step, (x - prev.translation()).norm());
    max_rot = std::max(max_rot, Eigen::AngleAxisd(prev.linear().transpose() * p.linear()).angle());
    if (t > 2 * dt) max_accel = std::max(max_accel, (v - prev_v).norm() / dt);
    prev = p;
    prev_v = v;
  }
  const double mean_speed = path / tr.duration_s();
  std::printf(
      "[ freehand ] mean speed %.4f m/s, height %.4f..%.4f m, max tilt %.1f deg, "
      "max accel %.3f m/s^2\n",
      mean_speed, min_z, max_z, max_tilt / kDeg, max_accel);
  EXPECT_NEAR(mean_speed, tc.freehand_speed_mps, 0.1 * tc.freehand_speed_mps);
  EXPECT_GE(min_z, tc.probe_height_m - tc.freehand_height_range_m - 1e-9);
  EXPECT_LE(max_z, tc.probe_height_m + tc.freehand_height_range_m + 1e-9);
  EXPECT_GT(max_z - min_z, 0.5 * tc.freehand_height_range_m) << "the height must wander";
  // Roll and pitch each within the limit: the beam's tilt within sqrt(2) times it.
  EXPECT_LE(max_tilt, std::sqrt(2.0) * tc.freehand_tilt_deg * kDeg + 1e-9);
  EXPECT_GT(max_tilt, 0.3 * tc.freehand_tilt_deg * kDeg) << "the orientation must wander";
  // Smooth: no jumps (1 ms steps stay at hand speed), bounded acceleration.
  EXPECT_LT(max_step, 1e-4);
  EXPECT_LT(max_rot, 0.1 * kDeg);
  EXPECT_LT(max_accel, 1.0);
}

TEST(SimMotion, FreehandIsDeterministicBySeed) {
  const auto a = Simulation::create(freehand(3));
  const auto b = Simulation::create(freehand(3));
  const auto c = Simulation::create(freehand(4));
  double same = 0, differ = 0;
  for (double t = 0; t <= 30.0; t += 0.25) {
    same = std::max(same, (a->trajectory().flange_to_base(t).matrix() -
                           b->trajectory().flange_to_base(t).matrix())
                              .norm());
    differ = std::max(differ, (a->trajectory().probe_to_base(t).translation() -
                               c->trajectory().probe_to_base(t).translation())
                                  .norm());
  }
  EXPECT_EQ(same, 0.0);
  EXPECT_GT(differ, 0.01) << "another seed must give another path";
}

TEST(SimMotion, VerticalKindBobsOverTheBoxCentre) {
  const SimConfig c = flat_bottom_sim_config();
  const auto sim = Simulation::create(c);
  const Trajectory& tr = sim->trajectory();
  const auto& t = c.trajectory;
  EXPECT_NEAR(tr.probe_to_base(0).translation().z(), t.probe_height_m + t.vertical_amplitude_m,
              1e-12);
  EXPECT_NEAR(tr.probe_to_base(0.5 * t.vertical_period_s).translation().z(),
              t.probe_height_m - t.vertical_amplitude_m, 1e-12);
  const Eigen::Vector3d p0 = tr.probe_to_base(0).translation(),
                        p1 = tr.probe_to_base(1.3).translation();
  EXPECT_NEAR((p0 - p1).head<2>().norm(), 0.0, 1e-12) << "no horizontal motion";
  EXPECT_NEAR(tilt_of(tr.probe_to_base(1.3)), 0.0, 1e-12);
  EXPECT_DOUBLE_EQ(sim->duration_s(), t.vertical_duration_s);
}

TEST(SimMotion, PoseRateOfCb3AndESeries) {
  for (double hz : {125.0, 500.0}) {
    SimConfig c = quick_sim_config();
    c.pose_rate_hz = hz;
    c.pose_noise.stamp_jitter_s = 0;
    const auto sim = Simulation::create(c);
    SimPoseSource src(sim);
    PoseSample a, b;
    ASSERT_EQ(src.read(&a, nullptr, nullptr), PoseSource::ReadResult::kPose);
    ASSERT_EQ(src.read(&b, nullptr, nullptr), PoseSource::ReadResult::kPose);
    EXPECT_EQ(b.t_sample_ns - a.t_sample_ns, static_cast<TimeNs>(std::llround(1e9 / hz)));
    const double span = 1e-9 * static_cast<double>(sim->pose_time_ns(sim->pose_count() - 1));
    EXPECT_NEAR(static_cast<double>(sim->pose_count()), span * hz + 1, 1.0);
    EXPECT_GE(span, 1e-9 * static_cast<double>(sim->frame_time_ns(sim->frame_count() - 1)));
  }
}

// A capture latency d: frame k shows the scene at k / fps but is stamped k / fps + d (the grabber
// stamps it on arrival); the pose stream is not delayed and covers the late stamps.
TEST(SimMotion, VideoDelayStampsFramesLateButShowsTheEarlierScene) {
  SimConfig c = quick_sim_config();
  c.trajectory.pass_length_scale = 0.2;
  SimConfig d = c;
  d.video_delay_s = 0.050;
  const auto sim_c = Simulation::create(c), sim_d = Simulation::create(d);
  SimFrameSource fc(sim_c), fd(sim_d);
  std::vector<std::uint8_t> ic(static_cast<std::size_t>(fc.width()) * fc.height()), id(ic.size());
  FrameInfo a, b;
  for (int k = 0; k < 20; ++k) {  // frame 20 (t = 0.667 s, moving)
    ASSERT_EQ(fc.read(ic.data(), &a), FrameSource::ReadResult::kFrame);
    ASSERT_EQ(fd.read(id.data(), &b), FrameSource::ReadResult::kFrame);
  }
  EXPECT_EQ(b.t_capture_ns - a.t_capture_ns, 50'000'000);
  EXPECT_EQ(std::memcmp(ic.data(), id.data(), ic.size()), 0) << "same scene, later stamp";
  const TimeNs last_stamp = sim_d->frame_time_ns(sim_d->frame_count() - 1) + 50'000'000;
  EXPECT_GE(sim_d->pose_time_ns(sim_d->pose_count() - 1), last_stamp + 90'000'000);
}

TEST(SimMotion, DroppedFramesAreSeededBurstyAndLeaveGaps) {
  SimConfig c = quick_sim_config();
  c.frame_drops.probability = 0.02;
  c.frame_drops.burst_mean = 3.0;
  const auto sim = Simulation::create(c);
  const std::uint64_t n = sim->frame_count();
  std::uint64_t dropped = 0, bursts = 0;
  for (std::uint64_t k = 0; k < n; ++k) {
    dropped += sim->frame_dropped(k);
    bursts += sim->frame_dropped(k) && (k == 0 || !sim->frame_dropped(k - 1));
  }
  EXPECT_EQ(dropped, sim->frames_dropped());
  ASSERT_GT(bursts, 0u);
  const double mean_burst = static_cast<double>(dropped) / bursts;
  const double share = static_cast<double>(dropped) / n;
  // Stationary share of a Gilbert chain: p / (p + 1 / burst_mean) = 0.0566.
  std::printf("[ drops ] %llu of %llu frames in %llu bursts (mean %.2f), share %.4f\n",
              static_cast<unsigned long long>(dropped), static_cast<unsigned long long>(n),
              static_cast<unsigned long long>(bursts), mean_burst, share);
  EXPECT_NEAR(share, 0.02 / (0.02 + 1.0 / 3.0), 0.03);
  EXPECT_GT(mean_burst, 1.5);
  EXPECT_LT(mean_burst, 6.0);
  // The same seed loses the same frames; another seed others.
  const auto same = Simulation::create(c);
  c.seed = 2;
  const auto other = Simulation::create(c);
  bool all_same = true, any_other = false;
  for (std::uint64_t k = 0; k < n; ++k) {
    all_same &= same->frame_dropped(k) == sim->frame_dropped(k);
    any_other |= other->frame_dropped(k) != sim->frame_dropped(k);
  }
  EXPECT_TRUE(all_same);
  EXPECT_TRUE(any_other);
  EXPECT_FALSE(sim->frame_dropped(0));
  SimConfig none = quick_sim_config();
  EXPECT_EQ(Simulation::create(none)->frames_dropped(), 0u);
}

// Through the whole pipeline: the grabber sees the gaps in the frame numbers.
TEST(SimMotion, PipelineCountsTheFramesTheCaptureLost) {
  ConfigResult cr = load_config("");
  ASSERT_TRUE(cr.errors.empty());
  Config cfg = cr.config;
  cfg.sim = quick_sim_config();
  cfg.sim.trajectory.pass_length_scale = 0.15;
  cfg.sim.trajectory.tilt_angles_deg.clear();
  cfg.sim.frame_drops.probability = 0.05;
  cfg.sim.frame_drops.burst_mean = 2.0;
  Sources src = make_sources(cfg);
  const std::shared_ptr<const Simulation> sim = src.simulation;
  ASSERT_GT(sim->frames_dropped(), 0u);
  Pipeline p(cfg, std::move(src.frames), std::move(src.poses), /*pace=*/false, /*realtime=*/false);
  p.start();
  p.join();
  const Pipeline::FrameTotals t = p.frame_totals();
  std::uint64_t trailing = 0;  // drops after the last delivered frame leave no gap to see
  for (std::uint64_t k = sim->frame_count(); k-- > 0 && sim->frame_dropped(k);) ++trailing;
  EXPECT_EQ(t.in, sim->frame_count() - sim->frames_dropped());
  const std::string json = p.summary_json(1.0, "");
  char want[64];
  std::snprintf(want, sizeof want, "\"source_gaps\": %llu",
                static_cast<unsigned long long>(sim->frames_dropped() - trailing));
  EXPECT_NE(json.find(want), std::string::npos) << json.substr(0, 600);
}

TEST(SimMotion, MotionKeysParse) {
  const auto p = std::filesystem::temp_directory_path() / "es_sim_motion.toml";
  std::ofstream(p) << "[sim]\npose_rate_hz = 500\nvideo_delay_s = 0.05\n"
                      "[sim.trajectory]\nkind = \"freehand\"\nfreehand_duration_s = 12\n"
                      "freehand_tilt_deg = 10\nsweep_yaw_deg = 30\n"
                      "[sim.frame_drops]\nprobability = 0.01\nburst_mean = 4\n";
  const ConfigResult r = load_config(p.string());
  ASSERT_TRUE(r.errors.empty()) << r.errors.front();
  EXPECT_EQ(r.config.sim.trajectory.kind, Kind::kFreehand);
  EXPECT_DOUBLE_EQ(r.config.sim.trajectory.freehand_duration_s, 12.0);
  EXPECT_DOUBLE_EQ(r.config.sim.trajectory.freehand_tilt_deg, 10.0);
  EXPECT_DOUBLE_EQ(r.config.sim.pose_rate_hz, 500.0);
  EXPECT_DOUBLE_EQ(r.config.sim.frame_drops.burst_mean, 4.0);
  std::ofstream(p) << "[sim.trajectory]\nkind = \"zigzag\"\n";
  const ConfigResult bad = load_config(p.string());
  ASSERT_FALSE(bad.errors.empty());
  EXPECT_NE(bad.errors.front().find("sim.trajectory.kind"), std::string::npos)
      << bad.errors.front();
  std::ofstream(p) << "[sim]\npreset = \"flat_bottom\"\n";
  const ConfigResult flat = load_config(p.string());
  ASSERT_TRUE(flat.errors.empty()) << flat.errors.front();
  EXPECT_EQ(flat.config.sim.trajectory.kind, Kind::kVertical);
  EXPECT_FALSE(flat.config.sim.scene.airplane);
}
