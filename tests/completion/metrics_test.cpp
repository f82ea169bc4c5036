// Completion metrics and the mirror-symmetry baseline.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <random>

#include "inference/completion/completion_metrics.h"
#include "inference/completion/mirror_symmetry.h"
#include "inference/completion/training_pairs.h"
#include "inference/dataset/procedural_shapes.h"

namespace echosight::completion {
namespace {

std::vector<Eigen::Vector3f> grid_cloud(float spacing) {
  std::vector<Eigen::Vector3f> p;
  for (int i = 0; i < 30; ++i)
    for (int j = 0; j < 30; ++j) p.emplace_back(spacing * i, spacing * j, 0.0f);
  return p;
}

TEST(CompletionMetrics, IdenticalCloudsScorePerfectly) {
  const auto a = grid_cloud(0.02f);
  const CompletionScore s = score_completion(a, a);
  EXPECT_EQ(s.cd_l1, 0.0);
  EXPECT_EQ(s.cd_l2, 0.0);
  EXPECT_EQ(s.fscore, 1.0);
}

TEST(CompletionMetrics, ShiftedCloudGivesTheShift) {
  // Spacing 0.02 on a 0.58 m square: diagonal 0.82, tau = 0.0082.
  const auto a = grid_cloud(0.02f);
  for (float d : {0.004f, 0.009f}) {
    auto b = a;
    for (auto& p : b) p.z() += d;
    const CompletionScore s = score_completion(b, a);
    EXPECT_NEAR(s.cd_l1, 1000.0 * d, 1e-3);
    EXPECT_NEAR(s.cd_l2, 1000.0 * 2 * d * d, 1e-5);
    EXPECT_EQ(s.fscore, d < fscore_threshold(a) ? 1.0 : 0.0) << d;
  }
}

TEST(CompletionMetrics, PrecisionAndRecallAreOneSided) {
  const auto truth = grid_cloud(0.02f);
  std::vector<Eigen::Vector3f> half(truth.begin(), truth.begin() + truth.size() / 2);
  const CompletionScore s = score_completion(half, truth);
  EXPECT_EQ(s.precision, 1.0);
  EXPECT_NEAR(s.recall, 0.5, 1e-9);
  EXPECT_NEAR(s.fscore, 2 * 0.5 / 1.5, 1e-9);
  EXPECT_TRUE(std::isinf(score_completion({}, truth).cd_l1));
}

TEST(MirrorSymmetry, FindsTheAirplanesPlaneAndCompletesTheMissingHalf) {
  seg::DatasetRng rng(11);
  const seg::LabelledMesh plane = seg::random_airplane(rng, 0.004f);
  std::vector<Eigen::Vector3f> full = sample_surface(plane, 6000, rng);
  // Centre and scale like the pairs, turn by 40 deg about z: the plane of symmetry is then
  // normal to the turned y axis.
  Eigen::Vector3f lo = full[0], hi = full[0];
  for (const auto& p : full) {
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
  }
  const Eigen::Matrix3f turn = Eigen::AngleAxisf(0.7f, Eigen::Vector3f::UnitZ()).toRotationMatrix();
  const Eigen::Vector3f mid = 0.5f * (lo + hi);
  const float s = (hi - lo).norm();
  for (auto& p : full) p = turn * (p - Eigen::Vector3f(mid.x(), 0, mid.z())) / s;
  const Eigen::Vector3f axis = turn * Eigen::Vector3f::UnitY();
  // Sliced like the pairs: a vertical plane through the centre, 45 deg off the symmetry plane.
  const Eigen::Vector3f cut = turn * Eigen::Vector3f(1, 1, 0).normalized();
  std::vector<Eigen::Vector3f> half;
  for (const auto& p : full)
    if (p.dot(cut) > 0) half.push_back(p);
  SymmetryPlane found;
  const auto completed = mirror_complete(half, {}, &found);
  EXPECT_GT(std::abs(found.normal.dot(axis)), 0.99f) << found.normal.transpose();
  EXPECT_NEAR(found.offset * (found.normal.dot(axis) > 0 ? 1 : -1), 0.0f, 0.02f);
  const CompletionScore before = score_completion(half, full),
                        after = score_completion(completed, full);
  // What a 45 deg slice took from both sides (the tail or the nose) no mirror brings back, so the
  // gain is partial (measured: CD-L1 29.4 -> 24.1, F 0.73 -> 0.78).
  EXPECT_LT(after.cd_l1, 0.9 * before.cd_l1);
  EXPECT_GT(after.fscore, before.fscore + 0.03);
}

}  // namespace
}  // namespace echosight::completion
