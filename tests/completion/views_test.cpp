// Views: cameras, z-buffer, mesh ray casting, back-projection, erosion, outlier removal.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "inference/completion/back_projection.h"
#include "inference/completion/completion_metrics.h"
#include "inference/completion/point_grid.h"
#include "inference/completion/projection.h"
#include "inference/dataset/mesh_builder.h"

namespace echosight::completion {
namespace {

struct Oriented {
  std::vector<Eigen::Vector3f> points, normals;
};

// Dense samples of the surface of an axis-aligned box (convex, so a point is visible from a
// camera exactly when its face turns towards it).
Oriented box_surface(const Eigen::Vector3f& half, int per_edge) {
  Oriented o;
  for (int axis = 0; axis < 3; ++axis)
    for (int sign = -1; sign <= 1; sign += 2)
      for (int i = 0; i < per_edge; ++i)
        for (int j = 0; j < per_edge; ++j) {
          Eigen::Vector3f p, n = Eigen::Vector3f::Zero();
          const int a1 = (axis + 1) % 3, a2 = (axis + 2) % 3;
          p[axis] = static_cast<float>(sign) * half[axis];
          p[a1] = half[a1] * (2.0f * (static_cast<float>(i) + 0.5f) / per_edge - 1.0f);
          p[a2] = half[a2] * (2.0f * (static_cast<float>(j) + 0.5f) / per_edge - 1.0f);
          n[axis] = static_cast<float>(sign);
          o.points.push_back(p);
          o.normals.push_back(n);
        }
  return o;
}

std::vector<Eigen::Vector3f> visible_part(const ViewRig& rig, const Oriented& o) {
  std::vector<Eigen::Vector3f> vis;
  for (std::size_t i = 0; i < o.points.size(); ++i)
    for (int v = 0; v < ViewRig::kViews; ++v)
      if (o.normals[i].dot(rig.camera(v).position - o.points[i]) > 1e-6f) {
        vis.push_back(o.points[i]);
        break;
      }
  return vis;
}

BackProjectOptions raw() {
  BackProjectOptions b;
  b.erosion = 0;
  b.sor_k = 0;
  b.on_ray = false;
  b.view_consistency = false;
  return b;
}

TEST(ViewRig, CamerasLookAtTheOriginAndSeeTheUnitSphere) {
  const ViewRig rig(64, 64);
  for (int v = 0; v < ViewRig::kViews; ++v) {
    const PixelHit h = rig.project(v, Eigen::Vector3f::Zero());
    ASSERT_TRUE(h.inside);
    EXPECT_NEAR(h.depth, 3.0f, 1e-5f);
    EXPECT_TRUE((h.col == 31 || h.col == 32) && (h.row == 31 || h.row == 32));
    // The ray through a pixel projects back into that pixel.
    const Eigen::Vector3f p = rig.camera(v).position + 2.5f * rig.ray(v, 10, 50);
    const PixelHit q = rig.project(v, p);
    EXPECT_EQ(q.col, 10);
    EXPECT_EQ(q.row, 50);
  }
  std::mt19937 gen(3);
  std::normal_distribution<float> nd;
  for (int i = 0; i < 2000; ++i) {
    const Eigen::Vector3f p = Eigen::Vector3f(nd(gen), nd(gen), nd(gen)).normalized() * 0.999f;
    for (int v = 0; v < ViewRig::kViews; ++v) EXPECT_TRUE(rig.project(v, p).inside);
  }
  // World up stays up: a point above the origin is in the upper half of every view.
  for (int v = 0; v < ViewRig::kViews; ++v) EXPECT_LT(rig.project(v, {0, 0, 0.5f}).row, 32);
}

TEST(Projection, ZBufferKeepsTheNearestPointInEitherOrder) {
  const ViewRig rig(32, 32);
  const Camera& c = rig.camera(0);
  const Eigen::Vector3f near_p = c.position + 2.6f * c.forward,
                        far_p = c.position + 3.3f * c.forward;
  for (int order = 0; order < 2; ++order) {
    const std::vector<Eigen::Vector3f> pts = order ? std::vector<Eigen::Vector3f>{far_p, near_p}
                                                   : std::vector<Eigen::Vector3f>{near_p, far_p};
    const MultiView mv = project_points(rig, pts);
    const PixelHit h = rig.project(0, near_p);
    ASSERT_EQ(h.col, rig.project(0, far_p).col);
    ASSERT_EQ(h.row, rig.project(0, far_p).row);
    EXPECT_TRUE(mv.at(0, h.row, h.col).isApprox(encode_xyz(near_p), 1e-6f)) << "order " << order;
    std::size_t view0 = 0;  // both points share view 0's pixel: one foreground pixel there
    for (int r = 0; r < 32; ++r)
      for (int col = 0; col < 32; ++col) view0 += mv.foreground(0, r, col) ? 1 : 0;
    EXPECT_EQ(view0, 1u) << "order " << order;
  }
}

TEST(Projection, PointsOutsideTheCubeAreDroppedAndCounted) {
  const ViewRig rig(16, 16);
  ProjectionStats st;
  const MultiView mv = project_points(rig, {{1.5f, 0, 0}, {0, 0, 0.2f}}, 0, &st);
  EXPECT_EQ(st.dropped, 1u);
  EXPECT_EQ(mv.foreground_count(), 4u);
}

TEST(Projection, DenseCloudRoundTripRecoversItsVisibleSurface) {
  const ViewRig rig(128, 128);
  const Oriented box = box_surface({0.5f, 0.3f, 0.2f}, 300);
  const std::vector<Eigen::Vector3f> visible = visible_part(rig, box);
  ASSERT_GT(visible.size(), box.points.size() / 2);
  const std::vector<Eigen::Vector3f> back = back_project(project_points(rig, box.points), raw());
  ASSERT_GT(back.size(), 1000u);
  const CompletionScore s = score_completion(back, visible);
  // Pixel footprint at the object: about 2 * 3 * 0.354 / 128 = 0.017; CD-L1 well under it.
  EXPECT_LT(s.cd_l1, 5.0) << "CD-L1 x1000";
  EXPECT_GT(s.precision, 0.999);  // every recovered point is a visible surface point
  // Recall at 1 % of the diagonal (0.012): the views sample the visible faces that densely.
  EXPECT_GT(s.recall, 0.95);
  // And the hidden faces are not recovered: the bottom (-z) face is seen by two cameras, so
  // check the full cloud is covered worse than the visible part.
  const CompletionScore all = score_completion(back, box.points);
  EXPECT_LE(all.recall, s.recall);
}

TEST(Projection, MeshRaycastMatchesDenseSurfaceSamples) {
  seg::MeshBuilder b;
  b.add_box({0.1f, -0.05f, 0.0f}, {0.4f, 0.25f, 0.3f}, 0.05f, 1);
  const seg::LabelledMesh m = b.take();
  const ViewRig rig(96, 96);
  ProjectionStats st;
  const MultiView mv = project_mesh(rig, m.vertices, m.faces, &st);
  EXPECT_EQ(st.dropped, 0u);
  const std::vector<Eigen::Vector3f> hits = back_project(mv, raw());
  ASSERT_GT(hits.size(), 2000u);
  // Every hit is on the box surface: on one face plane, inside the others.
  for (const auto& p : hits) {
    const Eigen::Vector3f q = (p - Eigen::Vector3f(0.1f, -0.05f, 0.0f)).cwiseAbs();
    const Eigen::Vector3f half(0.4f, 0.25f, 0.3f);
    const float on_face = (q - half).cwiseAbs().minCoeff();
    ASSERT_LT(on_face, 1e-4f) << p.transpose();
    ASSERT_TRUE((q.array() <= half.array() + 1e-4f).all()) << p.transpose();
  }
  // The same views from dense points of the same box agree within the pixel footprint.
  Oriented box = box_surface({0.4f, 0.25f, 0.3f}, 400);
  for (auto& p : box.points) p += Eigen::Vector3f(0.1f, -0.05f, 0.0f);
  const auto from_points = back_project(project_points(rig, box.points), raw());
  EXPECT_LT(score_completion(hits, from_points).cd_l1, 10.0);
}

TEST(BackProjection, ErosionShrinksASquareByOnePixelPerPass) {
  MultiView mv(20, 20);
  for (int r = 5; r < 15; ++r)
    for (int c = 5; c < 15; ++c) mv.at(1, r, c) = encode_xyz({0.1f, 0.2f, 0.3f});
  for (int pass = 0; pass <= 3; ++pass) {
    const auto m = eroded_mask(mv, 1, pass);
    std::size_t n = 0;
    for (auto x : m) n += x;
    const std::size_t side = 10 - 2 * static_cast<std::size_t>(pass);
    EXPECT_EQ(n, side * side) << "pass " << pass;
  }
  BackProjectOptions o = raw();
  o.erosion = 1;
  BackProjectStats st;
  EXPECT_EQ(back_project(mv, o, &st).size(), 64u);
  EXPECT_EQ(st.foreground, 100u);
  EXPECT_EQ(st.eroded, 36u);
}

TEST(BackProjection, OnRayKeepsTheDepthAndPutsThePointOnItsPixelsRay) {
  const ViewRig rig(32, 32);
  MultiView mv(32, 32);
  // A pixel whose XYZ lies off its own ray (as a network's can): 0.05 across it.
  const int v = 2, row = 11, col = 19;
  const Camera& cam = rig.camera(v);
  const Eigen::Vector3f ray = rig.ray(v, static_cast<float>(col), static_cast<float>(row));
  const Eigen::Vector3f on = cam.position + 3.0f * ray;
  const Eigen::Vector3f off = on + 0.05f * cam.right;
  mv.at(v, row, col) = encode_xyz(off);
  BackProjectOptions o = raw();
  const std::vector<Eigen::Vector3f> direct = back_project(mv, o);
  ASSERT_EQ(direct.size(), 1u);
  EXPECT_NEAR((direct[0] - off).norm(), 0.0f, 1e-5f);
  o.on_ray = true;
  const std::vector<Eigen::Vector3f> snapped = back_project(mv, o);
  ASSERT_EQ(snapped.size(), 1u);
  EXPECT_NEAR((snapped[0] - cam.position).dot(cam.forward), (off - cam.position).dot(cam.forward),
              1e-5f);  // the same depth
  const Eigen::Vector3f d = snapped[0] - cam.position;
  EXPECT_NEAR((d - d.dot(ray) * ray).norm(), 0.0f, 1e-5f);  // on the ray
  EXPECT_GT((snapped[0] - off).norm(), 0.04f);
}

// The views of a box, one pixel of view 0 then given a point 0.4 too deep along its own ray
// (as an unsure network writes): the consistency test keeps every true point, and the wrong one
// is dropped (XYZ read directly) or moved back along its ray into the four silhouettes' hull.
TEST(BackProjection, ViewConsistencyDropsOrMovesAPointOffTheOtherSilhouettes) {
  const ViewRig rig(64, 64);
  const Oriented box = box_surface({0.3f, 0.2f, 0.1f}, 200);
  MultiView mv = project_points(rig, box.points);
  int row = -1, col = -1;
  for (int r = 28; r < 36 && row < 0; ++r)
    for (int c = 28; c < 36 && row < 0; ++c)
      if (mv.foreground(0, r, c)) row = r, col = c;
  ASSERT_GE(row, 0);
  const Camera& cam = rig.camera(0);
  const Eigen::Vector3f ray = rig.ray(0, static_cast<float>(col), static_cast<float>(row));
  const Eigen::Vector3f truth = decode_xyz(mv.at(0, row, col));
  const float at = (truth - cam.position).dot(ray);
  mv.at(0, row, col) = encode_xyz(cam.position + (at + 0.4f) * ray);
  BackProjectOptions o = raw();
  const std::size_t all = back_project(mv, o).size();
  o.view_consistency = true;
  BackProjectStats dropped;
  EXPECT_EQ(back_project(mv, o, &dropped).size(), all - 1);
  EXPECT_EQ(dropped.inconsistent, 1u);
  EXPECT_EQ(dropped.moved, 0u);
  o.on_ray = true;
  BackProjectStats moved;
  const std::vector<Eigen::Vector3f> pts = back_project(mv, o, &moved);
  EXPECT_EQ(pts.size(), all);
  EXPECT_EQ(moved.inconsistent, 0u);
  EXPECT_GE(moved.moved, 1u);
  // The moved point: on its ray, back towards the box from 0.4 behind its front face, at most
  // the box's largest extent (0.75) behind it.
  float moved_at = 1e9f;
  for (const Eigen::Vector3f& p : pts) {
    const Eigen::Vector3f d = p - cam.position;
    if ((d - d.dot(ray) * ray).norm() < 1e-4f) moved_at = d.dot(ray) - at;
  }
  EXPECT_LT(moved_at, 0.4f - 0.01f);
  EXPECT_GT(moved_at, 0.0f);
}

TEST(BackProjection, ExtraPointsJoinUpToTheirCapacity) {
  MultiView mv(8, 8);
  for (int r = 2; r < 4; ++r)
    for (int c = 2; c < 4; ++c) mv.at(0, r, c) = encode_xyz({0.1f, 0.0f, 0.0f});
  const std::vector<Eigen::Vector3f> extra = {{0.5f, 0.5f, 0.5f}, {-0.5f, 0.f, 0.f}, {0, 0, 0}};
  BackProjector bp(mv.views, 8, 8, raw(), 2);
  EXPECT_EQ(bp.run(mv), 4u);
  ASSERT_EQ(bp.run(mv, nullptr, extra.data(), extra.size()), 6u);  // the third does not fit
  EXPECT_EQ(bp.points()[4], extra[0]);
  EXPECT_EQ(bp.points()[5], extra[1]);
}

TEST(BackProjection, StatisticalOutlierRemovalDropsIsolatedPoints) {
  std::vector<Eigen::Vector3f> pts;
  for (int i = 0; i < 20; ++i)
    for (int j = 0; j < 20; ++j) pts.emplace_back(0.01f * i, 0.01f * j, 0.0f);
  pts.emplace_back(0.5f, 0.5f, 0.5f);
  pts.emplace_back(-0.4f, 0.1f, 0.2f);
  std::size_t removed = 0;
  const auto kept = remove_statistical_outliers(pts, 8, 2.0f, &removed);
  EXPECT_EQ(removed, 2u);
  for (const auto& p : kept) EXPECT_EQ(p.z(), 0.0f);
}

TEST(PointGrid, NearestAndKNearestMatchBruteForce) {
  std::mt19937 gen(7);
  std::uniform_real_distribution<float> u(-1, 1);
  std::vector<Eigen::Vector3f> pts(3000);
  for (auto& p : pts) p = {u(gen), 0.3f * u(gen), 0.05f * u(gen)};
  const PointGrid grid(pts);
  std::vector<float> knn;
  for (int q = 0; q < 300; ++q) {
    const Eigen::Vector3f x(1.5f * u(gen), u(gen), u(gen));  // some outside the box
    std::vector<float> d(pts.size());
    for (std::size_t i = 0; i < pts.size(); ++i) d[i] = (pts[i] - x).squaredNorm();
    std::vector<float> sorted = d;
    std::sort(sorted.begin(), sorted.end());
    std::uint32_t idx = 0;
    EXPECT_EQ(grid.nearest(x, &idx), sorted[0]);
    EXPECT_EQ(d[idx], sorted[0]);
    grid.k_nearest(x, 8, &knn);
    ASSERT_EQ(knn.size(), 8u);
    for (int k = 0; k < 8; ++k)
      EXPECT_EQ(knn[static_cast<std::size_t>(k)], sorted[static_cast<std::size_t>(k)]);
    // any_within agrees with the nearest distance at radii below, at and above it.
    for (float r2 : {0.0f, 0.5f * sorted[0], sorted[0], 1.01f * sorted[0], 0.0004f, 0.04f, 1.0f})
      EXPECT_EQ(grid.any_within(x, r2), sorted[0] <= r2) << "r2 " << r2;
  }
}

}  // namespace
}  // namespace echosight::completion
