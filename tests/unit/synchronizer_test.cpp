// SynchronizerStage driven step by step on one thread (no runner): interpolation and every
// drop reason.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>

#include "pipeline/stages/synchronizer_stage.h"

using namespace echosight;

namespace {

PoseSample pose(TimeNs t, double x, double yaw_rad) {
  PoseSample p;
  p.t_sample_ns = t;
  p.t_published_ns = t;
  p.position_m[0] = x;
  const Eigen::Quaterniond q(Eigen::AngleAxisd(yaw_rad, Eigen::Vector3d::UnitZ()));
  p.orientation_xyzw[0] = q.x();
  p.orientation_xyzw[1] = q.y();
  p.orientation_xyzw[2] = q.z();
  p.orientation_xyzw[3] = q.w();
  return p;
}

FrameMsg frame(TimeNs t, TimeNs grabbed) {
  FrameMsg f;
  f.t_capture_ns = t;
  f.t_grabbed_ns = grabbed;
  return f;
}

struct SyncRig {
  explicit SyncRig(SyncParams p = {}) : stage(p, &frames, &poses, &out, false, false) {}
  SpscRing<FrameMsg> frames{8};
  SpscRing<PoseSample> poses{64};
  SpscRing<SyncedFrameMsg> out{8};
  SynchronizerStage stage;
  SyncedFrameMsg run_one() {
    for (int i = 0; i < 10 && out.front() == nullptr; ++i) stage.step();
    EXPECT_NE(out.front(), nullptr);
    SyncedFrameMsg m = out.front() ? *out.front() : SyncedFrameMsg{};
    if (out.front()) out.pop();
    return m;
  }
};

}  // namespace

TEST(InterpolatePose, LinearTranslationAndSlerpRotation) {
  const PoseSample a = pose(1'000'000'000, 0.0, 0.0), b = pose(1'010'000'000, 0.010, M_PI / 2);
  double p[3], q[4];
  interpolate_pose(a, b, 1'002'500'000, p, q);
  EXPECT_NEAR(p[0], 0.0025, 1e-12);
  const Eigen::Quaterniond got(q[3], q[0], q[1], q[2]);
  const Eigen::Quaterniond want(Eigen::AngleAxisd(M_PI / 8, Eigen::Vector3d::UnitZ()));
  EXPECT_NEAR(got.angularDistance(want), 0.0, 1e-9);
}

TEST(Synchronizer, InterpolatesBetweenBracketingPoses) {
  SyncRig r;
  for (int i = 0; i < 5; ++i) ASSERT_TRUE(r.poses.try_push(pose(i * 8'000'000, i * 0.008, 0)));
  ASSERT_TRUE(r.frames.try_push(frame(13'000'000, 13'000'000)));
  const SyncedFrameMsg m = r.run_one();
  EXPECT_EQ(m.drop, SyncDrop::kNone);
  EXPECT_NEAR(m.tracked_to_base_position_m[0], 0.013, 1e-9);
  EXPECT_EQ(r.stage.counters().out(), 1u);
}

TEST(Synchronizer, AppliesTheTemporalOffset) {
  SyncParams p;
  p.time_offset_s = -0.004;  // video is 4 ms late: the pose 4 ms earlier is the right one
  SyncRig r(p);
  for (int i = 0; i < 5; ++i) ASSERT_TRUE(r.poses.try_push(pose(i * 8'000'000, i * 0.008, 0)));
  ASSERT_TRUE(r.frames.try_push(frame(13'000'000, 13'000'000)));
  EXPECT_NEAR(r.run_one().tracked_to_base_position_m[0], 0.009, 1e-9);
}

TEST(Synchronizer, DropsFramesOlderThanEveryPose) {
  SyncRig r;
  ASSERT_TRUE(r.poses.try_push(pose(100'000'000, 0, 0)));
  ASSERT_TRUE(r.poses.try_push(pose(108'000'000, 0, 0)));
  ASSERT_TRUE(r.frames.try_push(frame(50'000'000, 50'000'000)));
  EXPECT_EQ(r.run_one().drop, SyncDrop::kBeforeFirstPose);
  EXPECT_EQ(r.stage.counters().drops(r.stage.drop_reason_index(SyncDrop::kBeforeFirstPose)), 1u);
}

TEST(Synchronizer, DropsFramesInAPoseGapInsteadOfInterpolatingAcrossIt) {
  SyncRig r;
  ASSERT_TRUE(r.poses.try_push(pose(0, 0, 0)));
  ASSERT_TRUE(r.poses.try_push(pose(500'000'000, 0.5, 0)));  // 0.5 s with no pose
  ASSERT_TRUE(r.frames.try_push(frame(250'000'000, 250'000'000)));
  EXPECT_EQ(r.run_one().drop, SyncDrop::kPoseGap);
}

TEST(Synchronizer, WaitsBoundedThenDropsWhenThePoseNeverComes) {
  SyncParams p;
  p.max_wait_s = 0.0;
  SyncRig r(p);
  ASSERT_TRUE(r.poses.try_push(pose(0, 0, 0)));
  ASSERT_TRUE(r.frames.try_push(frame(4'000'000, monotonic_ns() - 1'000'000)));
  EXPECT_EQ(r.run_one().drop, SyncDrop::kNoPoseInTime);
}

TEST(Synchronizer, WaitsForALatePoseWithinTheBound) {
  SyncParams p;
  p.max_wait_s = 5.0;
  SyncRig r(p);
  ASSERT_TRUE(r.poses.try_push(pose(0, 0, 0)));
  ASSERT_TRUE(r.frames.try_push(frame(4'000'000, monotonic_ns())));
  EXPECT_EQ(r.stage.step(), Stage::Step::kIdle) << "must wait: the later pose is not there yet";
  EXPECT_EQ(r.out.front(), nullptr);
  EXPECT_GT(r.stage.idle_wait_ns(), 0);
  ASSERT_TRUE(r.poses.try_push(pose(8'000'000, 0.008, 0)));
  const SyncedFrameMsg m = r.run_one();
  EXPECT_EQ(m.drop, SyncDrop::kNone);
  EXPECT_NEAR(m.tracked_to_base_position_m[0], 0.004, 1e-9);
}

TEST(Synchronizer, DropsWhenThePoseSourceEnded) {
  SyncRig r;
  ASSERT_TRUE(r.poses.try_push(pose(0, 0, 0)));
  r.poses.close();
  ASSERT_TRUE(r.frames.try_push(frame(4'000'000, monotonic_ns())));
  EXPECT_EQ(r.run_one().drop, SyncDrop::kPosesEnded);
}

TEST(Synchronizer, FinishesOnceFramesAreDrained) {
  SyncRig r;
  r.frames.close();
  EXPECT_EQ(r.stage.step(), Stage::Step::kFinished);
}

TEST(Synchronizer, LongHistoryEvictsOnlyWhatNoFrameNeeds) {
  SyncParams p;
  p.history = 4;
  SyncRig r(p);
  for (int i = 0; i < 40; ++i) ASSERT_TRUE(r.poses.try_push(pose(i * 8'000'000, i * 0.008, 0)));
  ASSERT_TRUE(r.frames.try_push(frame(300'000'000, 300'000'000)));  // needs poses 37 and 38
  const SyncedFrameMsg m = r.run_one();
  EXPECT_EQ(m.drop, SyncDrop::kNone);
  EXPECT_NEAR(m.tracked_to_base_position_m[0], 0.300, 1e-9);
}
