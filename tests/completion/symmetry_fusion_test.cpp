// The symmetry-guided completion (symmetry_fusion.h) and the allocation-free mirror search.
#include "inference/completion/symmetry_fusion.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "inference/completion/mirror_symmetry.h"
#include "inference/completion/projection.h"

namespace echosight::completion {
namespace {

// A solid symmetric about the plane y = 0 only: a box with a wedge nose at +x (so no plane
// x = c maps it onto itself), its surface sampled densely.
std::vector<Eigen::Vector3f> nosed_box(std::size_t n, std::uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> u(-1.0f, 1.0f);
  std::vector<Eigen::Vector3f> pts;
  while (pts.size() < n) {
    const float x = 0.3f * u(rng), y = 0.15f * u(rng), z = 0.1f * u(rng);
    switch (pts.size() % 4) {
      case 0:
        pts.emplace_back(x, y, z > 0 ? 0.1f : -0.1f);
        break;  // top and bottom
      case 1:
        pts.emplace_back(x, y > 0 ? 0.15f : -0.15f, z);
        break;  // the two sides
      case 2:
        pts.emplace_back(-0.3f, y, z);
        break;    // the stern
      default: {  // the nose: x in 0.3..0.45
        const float t = 0.5f * (u(rng) + 1.0f);
        pts.emplace_back(0.3f + 0.15f * t, (y > 0 ? 1.0f : -1.0f) * 0.15f * (1.0f - t), z);
      }
    }
  }
  return pts;
}

// Sliced like the training pairs: a vertical plane through the centre, 45 deg off the symmetry
// plane, so that part of what is left reflects onto itself (the search's evidence) and part
// into the missing half.
std::vector<Eigen::Vector3f> sliced(const std::vector<Eigen::Vector3f>& pts) {
  std::vector<Eigen::Vector3f> half;
  for (const auto& p : pts)
    if (p.x() + p.y() > 0) half.push_back(p);
  return half;
}

// Reflections of the sliced half that land in the missing half (x + y < 0 after y -> -y).
std::size_t into_the_missing_half(const std::vector<Eigen::Vector3f>& half) {
  std::size_t n = 0;
  for (const auto& p : half) n += p.x() - p.y() < 0;
  return n;
}

TEST(MirrorSearch, AReusedSearchFindsWhatAFreshOneFinds) {
  MirrorOptions o;
  o.directions = 32;
  o.subsample = 128;
  MirrorSearch reused(o, 3000);
  const auto a = sliced(nosed_box(2000, 1)), b = sliced(nosed_box(3000, 2));
  const SymmetryPlane pa = reused.find(a.data(), a.size());
  const SymmetryPlane pb = reused.find(b.data(), b.size());
  const SymmetryPlane fresh = best_symmetry_plane(b, o);
  EXPECT_EQ(pb.normal, fresh.normal);
  EXPECT_EQ(pb.offset, fresh.offset);
  EXPECT_EQ(pb.cost, fresh.cost);
  for (const SymmetryPlane& p : {pa, pb}) {
    EXPECT_GT(std::abs(p.normal.y()), 0.99f) << p.normal.transpose();
    EXPECT_NEAR(p.offset, 0.0f, 0.02f);
  }
  // More points than the search was sized for: the first max_points are used.
  MirrorSearch small(o, 100);
  const SymmetryPlane cut = small.find(b.data(), b.size());
  const std::vector<Eigen::Vector3f> first(b.begin(), b.begin() + 100);
  EXPECT_EQ(cut.normal, best_symmetry_plane(first, o).normal);
}

// The network's views are the judge: where they show the whole object the reflections of the
// measured half are kept; where they show only the measured half the reflections are dropped
// (bar those on the plane's own rim, which fall within the tolerance).
TEST(SymmetryFusion, KeepsTheReflectionsThatTheInpaintedViewsConfirm) {
  const ViewRig rig(64, 64);
  const auto full = nosed_box(8000, 3);
  const auto half = sliced(full);
  SymmetryOptions o;
  SymmetryFusion fusion(o, half.size(), 10);
  SymmetryStats s;

  const MultiView whole = project_points(rig, full, 1);
  std::size_t n = fusion.run(whole, rig, half.data(), half.size(), nullptr, 0, &s);
  EXPECT_GT(std::abs(s.plane.normal.y()), 0.99f) << s.plane.normal.transpose();
  EXPECT_EQ(s.reflections, half.size());
  EXPECT_EQ(s.kept + s.off_hull, half.size());
  EXPECT_GT(s.kept, 95 * half.size() / 100);
  EXPECT_EQ(n, half.size() + s.kept);
  for (std::size_t i = 0; i < half.size(); ++i) EXPECT_EQ(fusion.points()[i], half[i]);

  const std::size_t missing = into_the_missing_half(half);
  ASSERT_GT(missing, 15 * half.size() / 100);
  const MultiView measured = project_points(rig, half, 1);
  n = fusion.run(measured, rig, half.data(), half.size(), nullptr, 0, &s);
  // Those landing on the measured half stay; of the others the ones the four silhouettes'
  // hull cannot rule out (it is larger than the object: near the cut) stay too.
  EXPECT_GT(s.kept, 95 * (half.size() - missing) / 100);
  EXPECT_GT(s.off_hull, 50 * missing / 100);
  EXPECT_EQ(n, half.size() + s.kept);
}

// The network's own points join only where nothing kept lies within the gap; counts beyond the
// construction sizes are cut.
TEST(SymmetryFusion, AddsNetworkPointsOnlyInTheGaps) {
  const ViewRig rig(32, 32);
  const auto half = sliced(nosed_box(1000, 4));
  const MultiView empty(32, 32);  // no foreground: every reflection is dropped
  SymmetryOptions o;
  o.gap = 0.1f;
  SymmetryFusion fusion(o, half.size(), 3);
  const std::vector<Eigen::Vector3f> network = {half[0], half[5] + Eigen::Vector3f(0, 0, 0.05f),
                                                Eigen::Vector3f(0, -0.6f, 0),
                                                Eigen::Vector3f(0, -0.8f, 0)};
  SymmetryStats s;
  const std::size_t n =
      fusion.run(empty, rig, half.data(), half.size(), network.data(), network.size(), &s);
  EXPECT_EQ(s.kept, 0u);
  EXPECT_EQ(s.off_hull, half.size());
  EXPECT_EQ(s.network_added, 1u);  // the fourth is beyond the size given
  ASSERT_EQ(n, half.size() + 1);
  EXPECT_EQ(fusion.points()[n - 1], network[2]);
}

// The free-space test drops a reflection lying in front of the surface the views show.
TEST(SymmetryFusion, TheFreeSpaceTestDropsReflectionsBeforeTheInpaintedSurface) {
  const ViewRig rig(64, 64);
  const auto full = nosed_box(8000, 5);
  const auto half = sliced(full);
  // Views of the whole object with every pixel's surface put 0.2 deeper along its camera's
  // axis: every reflection then lies in front of it.
  MultiView views = project_points(rig, full, 1);
  for (int v = 0; v < views.views; ++v)
    for (int r = 0; r < views.height; ++r)
      for (int c = 0; c < views.width; ++c)
        if (views.foreground(v, r, c)) {
          const Eigen::Vector3f q = decode_xyz(views.at(v, r, c)) + 0.2f * rig.camera(v).forward;
          views.at(v, r, c) = encode_xyz(q);
        }
  SymmetryOptions o;
  SymmetryStats s;
  SymmetryFusion plain(o, half.size(), 0);
  plain.run(views, rig, half.data(), half.size(), nullptr, 0, &s);
  const std::size_t kept_plain = s.kept;
  o.depth_margin = 0.05f;
  SymmetryFusion carving(o, half.size(), 0);
  carving.run(views, rig, half.data(), half.size(), nullptr, 0, &s);
  EXPECT_GT(kept_plain, 95 * half.size() / 100);
  EXPECT_GT(s.in_free_space, 90 * half.size() / 100);
  EXPECT_LT(s.kept, kept_plain);
  EXPECT_EQ(s.kept + s.off_hull + s.in_free_space, half.size());
}

}  // namespace
}  // namespace echosight::completion
