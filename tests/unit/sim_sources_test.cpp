// Simulator sources and trajectory: frame clock and count, pose rate / jitter / noise statistics,
// exact poses with noise off, continuity and coverage of the scan, the default scan's length.
#include "pipeline/sim/sim_sources.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <cstdio>
#include <memory>
#include <vector>

#include "pipeline/geometry/angles.h"
#include "pipeline/geometry/rigid.h"
#include "pipeline/sim/simulation.h"

using namespace echosight;

namespace {

double rotation_angle(const Eigen::Matrix3d& a, const Eigen::Matrix3d& b) {
  return Eigen::AngleAxisd(a.transpose() * b).angle();
}

}  // namespace

TEST(SimSources, DefaultScanLengthAndPasses) {
  const auto sim = Simulation::create(default_sim_config());
  std::printf("[ default scan ] %.2f s, %llu frames, %llu poses, %zu segments\n", sim->duration_s(),
              static_cast<unsigned long long>(sim->frame_count()),
              static_cast<unsigned long long>(sim->pose_count()),
              sim->trajectory().segments().size());
  EXPECT_LE(sim->duration_s(), 100.0);
  EXPECT_GE(sim->duration_s(), 40.0);
  EXPECT_EQ(sim->frame_count(),
            static_cast<std::uint64_t>(std::floor(sim->duration_s() * 30.0)) + 1);
  int passes = 0;
  for (const Trajectory::Segment& s : sim->trajectory().segments())
    passes += s.kind == Trajectory::Segment::Kind::kPass;
  EXPECT_EQ(passes, 3 + 2 * 2);
  const auto quick = Simulation::create(quick_sim_config());
  std::printf("[ quick scan ] %.2f s, %llu frames\n", quick->duration_s(),
              static_cast<unsigned long long>(quick->frame_count()));
  EXPECT_GE(quick->duration_s(), 8.0);
  EXPECT_LE(quick->duration_s(), 20.0);
}

TEST(SimSources, TrajectoryIsContinuousAndCoversTheObjects) {
  const auto sim = Simulation::create(default_sim_config());
  const Trajectory& tr = sim->trajectory();
  const Eigen::AlignedBox3d box = sim->scene().objects_box();
  Eigen::Isometry3d prev = tr.probe_to_base(0);
  double max_step = 0, max_rot = 0, min_x = 1, max_x = 0;
  for (double t = 1e-3; t <= tr.duration_s() + 0.5; t += 1e-3) {
    const Eigen::Isometry3d p = tr.probe_to_base(t);
    max_step = std::max(max_step, (p.translation() - prev.translation()).norm());
    max_rot = std::max(max_rot, rotation_angle(p.linear(), prev.linear()));
    min_x = std::min(min_x, p.translation().x());
    max_x = std::max(max_x, p.translation().x());
    prev = p;
  }
  // At most ~60 mm/s and ~30 deg/s: no jumps anywhere (1 ms steps).
  EXPECT_LT(max_step, 60e-6);
  EXPECT_LT(max_rot, 30 * kDeg * 1e-3);
  EXPECT_LT(min_x, box.min().x());
  EXPECT_GT(max_x, box.max().x());
  // Starts and ends at rest.
  EXPECT_LT((tr.probe_to_base(0.01).translation() - tr.probe_to_base(0).translation()).norm(),
            1e-5);
  const double T = tr.duration_s();
  EXPECT_LT((tr.probe_to_base(T).translation() - tr.probe_to_base(T - 0.01).translation()).norm(),
            1e-5);
  // FlangeToBase = ProbeToBase * ProbeToFlange^-1.
  const Eigen::Isometry3d f = tr.flange_to_base(12.3) * sim->rig().probe_to_flange;
  EXPECT_LT((f.matrix() - tr.probe_to_base(12.3).matrix()).norm(), 1e-12);

  for (const Trajectory::Segment& s : tr.segments()) {
    if (s.kind != Trajectory::Segment::Kind::kPass) continue;
    const double mid = s.t0 + 0.5 * s.duration;
    const Eigen::Isometry3d p = tr.probe_to_base(mid);
    // 1 mm between frames at cruise speed.
    const double step = (tr.probe_to_base(mid + 1.0 / 30).translation() - p.translation()).norm();
    EXPECT_NEAR(step, 1e-3, 1e-6) << s.name;
    // The image plane is across the sweep: the probe's elevation axis (y) is the motion.
    const Eigen::Vector3d motion = (s.p1 - s.p0).normalized();
    EXPECT_GT(std::fabs(p.linear().col(1).dot(motion)), 1 - 1e-9) << s.name;
    // Level passes look straight down; tilted ones lean by the configured angle.
    const double lean = std::acos(-p.linear().col(2).z()) / kDeg;
    const double expected = s.name.rfind("grid", 0) == 0 ? 0.0 : 25.0;
    EXPECT_NEAR(lean, expected, 1e-4) << s.name;  // acos near 1 is ill-conditioned
  }
}

TEST(SimSources, FrameSourceClockAndEnd) {
  SimConfig cfg = quick_sim_config();
  cfg.video_delay_s = 0.004;
  cfg.trajectory.pass_length_scale = 0.2;  // a very short scan keeps the test fast
  cfg.trajectory.tilt_angles_deg.clear();
  const auto sim = Simulation::create(cfg);
  SimFrameSource src(sim);
  EXPECT_STREQ(src.name(), "sim");
  EXPECT_FALSE(src.is_live());
  EXPECT_EQ(src.width(), 820);
  EXPECT_EQ(src.height(), 616);
  EXPECT_EQ(src.first_timestamp_ns(), std::optional<TimeNs>(0));
  ASSERT_EQ(src.frame_count(), std::optional<std::uint64_t>(sim->frame_count()));
  src.set_time_shift(1'000'000'000'000);
  std::vector<std::uint8_t> img(820 * 616);
  FrameInfo info;
  std::uint64_t n = 0;
  while (src.read(img.data(), &info) == FrameSource::ReadResult::kFrame) {
    EXPECT_EQ(info.source_index, n);
    EXPECT_EQ(info.t_capture_ns, 1'000'000'000'000 + std::llround(n * 1e9 / 30.0) + 4'000'000);
    EXPECT_EQ(info.reject, FrameReject::kNone);
    ++n;
  }
  EXPECT_EQ(n, sim->frame_count());
  EXPECT_EQ(src.read(img.data(), &info), FrameSource::ReadResult::kEnd);
  // The last frame is at (or just before) the end of the trajectory.
  EXPECT_LE((n - 1) / 30.0, sim->duration_s() + 1e-9);
  EXPECT_GT(n / 30.0, sim->duration_s());
}

TEST(SimSources, PoseRateJitterAndNoiseStatistics) {
  const SimConfig cfg = quick_sim_config();
  const auto sim = Simulation::create(cfg);
  SimPoseSource src(sim);
  EXPECT_EQ(src.first_timestamp_ns(), std::optional<TimeNs>(0));
  src.set_time_shift(5'000);
  PoseSample p;
  PoseReject why;
  std::uint64_t where = 0, n = 0;
  double sj = 0, sj2 = 0, sp2[3] = {0, 0, 0}, sp[3] = {0, 0, 0}, max_rot = 0, max_jit = 0;
  TimeNs last = -1;
  while (src.read(&p, &why, &where) == PoseSource::ReadResult::kPose) {
    ASSERT_EQ(p.seq, n);
    ASSERT_EQ(where, n);
    const TimeNs nominal = 5'000 + std::llround(n * 1e9 / 125.0);
    ASSERT_GT(p.t_sample_ns, last);  // jitter never reorders
    last = p.t_sample_ns;
    const double jitter = 1e-9 * static_cast<double>(p.t_sample_ns - nominal);
    if (n == 0) {
      EXPECT_EQ(jitter, 0.0);
    }
    sj += jitter;
    sj2 += jitter * jitter;
    max_jit = std::max(max_jit, std::fabs(jitter));
    // The pose is the robot's at the nominal instant, plus noise.
    const Eigen::Isometry3d truth =
        sim->trajectory().flange_to_base(1e-9 * static_cast<double>(nominal - 5'000));
    const Eigen::Isometry3d got = isometry_from(p.position_m, p.orientation_xyzw);
    for (int i = 0; i < 3; ++i) {
      const double e = got.translation()[i] - truth.translation()[i];
      sp[i] += e;
      sp2[i] += e * e;
    }
    max_rot = std::max(max_rot, rotation_angle(got.linear(), truth.linear()));
    ++n;
  }
  EXPECT_EQ(src.read(&p, &why, &where), PoseSource::ReadResult::kEnd);
  ASSERT_EQ(n, sim->pose_count());
  // 125 Hz from 0 to pose_tail_s past the last frame.
  const double last_frame_s = (sim->frame_count() - 1) / 30.0;
  EXPECT_NEAR((n - 1) / 125.0, last_frame_s + cfg.pose_tail_s, 1.0 / 125.0);
  const double jit_sd = std::sqrt(sj2 / n - (sj / n) * (sj / n));
  std::printf(
      "[ poses ] %llu poses, stamp jitter sd %.1f us (max %.1f us), position sd %.1f %.1f %.1f um, "
      "max rotation error %.4f deg\n",
      static_cast<unsigned long long>(n), 1e6 * jit_sd, 1e6 * max_jit, 1e6 * std::sqrt(sp2[0] / n),
      1e6 * std::sqrt(sp2[1] / n), 1e6 * std::sqrt(sp2[2] / n), max_rot / kDeg);
  EXPECT_NEAR(jit_sd, cfg.pose_noise.stamp_jitter_s, 0.1 * cfg.pose_noise.stamp_jitter_s);
  EXPECT_LE(max_jit, 3 * cfg.pose_noise.stamp_jitter_s + 1e-9);
  for (int i = 0; i < 3; ++i) {
    EXPECT_NEAR(std::sqrt(sp2[i] / n), cfg.pose_noise.position_sigma_m,
                0.1 * cfg.pose_noise.position_sigma_m);
    EXPECT_NEAR(sp[i] / n, 0.0,
                5 * cfg.pose_noise.position_sigma_m / std::sqrt(static_cast<double>(n)));
  }
  EXPECT_LT(max_rot, 6 * cfg.pose_noise.rotation_sigma_rad * std::sqrt(3.0));
  EXPECT_GT(max_rot, 0.0);
}

TEST(SimSources, NoiseOffGivesExactPosesAndStamps) {
  SimConfig cfg = quick_sim_config();
  cfg.noise = false;
  const auto sim = Simulation::create(cfg);
  SimPoseSource src(sim);
  PoseSample p;
  PoseReject why;
  std::uint64_t where, n = 0;
  while (src.read(&p, &why, &where) == PoseSource::ReadResult::kPose) {
    ASSERT_EQ(p.t_sample_ns, std::llround(n * 1e9 / 125.0));
    const Eigen::Isometry3d truth =
        sim->trajectory().flange_to_base(1e-9 * static_cast<double>(p.t_sample_ns));
    const Eigen::Isometry3d got = isometry_from(p.position_m, p.orientation_xyzw);
    ASSERT_LT((got.matrix() - truth.matrix()).norm(), 1e-12);
    ++n;
  }
  EXPECT_EQ(n, sim->pose_count());
}

TEST(SimSources, SameSeedSamePosesOtherSeedOtherNoise) {
  const SimConfig cfg = quick_sim_config();
  SimConfig other = cfg;
  other.seed = 99;
  const auto a = Simulation::create(cfg), b = Simulation::create(other);
  SimPoseSource pa(a), pa2(a), pb(b);
  PoseSample x, y, z;
  int differ = 0;
  for (std::uint64_t k = 0; k < 200; ++k) {
    pa.sample(k, &x);
    pa2.sample(k, &y);
    pb.sample(k, &z);
    ASSERT_EQ(x.t_sample_ns, y.t_sample_ns);
    for (int i = 0; i < 3; ++i) ASSERT_EQ(x.position_m[i], y.position_m[i]);
    differ += x.position_m[0] != z.position_m[0];
  }
  EXPECT_GT(differ, 190);
}

TEST(SimSources, ConfigValidation) {
  EXPECT_EQ(default_sim_config().validate(), "");
  EXPECT_EQ(quick_sim_config().validate(), "");
  SimConfig c;
  c.fps = 0;
  EXPECT_NE(c.validate().find("sim.fps"), std::string::npos);
  EXPECT_THROW(Simulation::create(c), std::invalid_argument);
  c = SimConfig{};
  c.trajectory.grid_passes = 0;
  c.trajectory.tilt_angles_deg.clear();
  EXPECT_NE(c.validate().find("no passes"), std::string::npos);
  c = SimConfig{};
  c.render.elevation_rays = 0;
  EXPECT_NE(c.validate().find("elevation_rays"), std::string::npos);
}
