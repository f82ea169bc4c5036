// Simulator scene: exact SDF primitives, the union's distance and labels, ray casting, the
// gravel bed's distance approximation, the ground-truth samplers and the PLY writer.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

#include "pipeline/geometry/angles.h"
#include "pipeline/sim/scene.h"
#include "pipeline/sim/sdf_primitive.h"
#include "pipeline/sim/sim_random.h"
#include "pipeline/sim/simulation.h"
#include "pipeline/sim/truth.h"

using namespace echosight;

namespace {

Eigen::Vector3d random_point(std::uint64_t k, const Eigen::Vector3d& lo,
                             const Eigen::Vector3d& hi) {
  Eigen::Vector3d p;
  for (int i = 0; i < 3; ++i)
    p[i] = lo[i] + (hi[i] - lo[i]) * sim_random::uniform(sim_random::hash(77, k, i));
  return p;
}

// The object frame the scene places the airplane with (scene.cpp), to name points on it.
Eigen::Isometry3d airplane_frame(const SimSceneConfig& c) {
  Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
  t.linear() =
      Eigen::AngleAxisd(c.airplane_yaw_deg * kDeg, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  t.translation() =
      Eigen::Vector3d(c.airplane_x_m, c.airplane_y_m, c.bed_thickness_m - c.airplane_sink_m);
  return t;
}

}  // namespace

TEST(SimSdf, CapsuleIsExact) {
  const SdfPrimitive c = SdfPrimitive::capsule({0, 0, 0}, {1, 0, 0}, 0.1, 1);
  EXPECT_NEAR(c.sdf({0.5, 0.3, 0}), 0.2, 1e-15);
  EXPECT_NEAR(c.sdf({1.5, 0, 0}), 0.4, 1e-15);
  EXPECT_NEAR(c.sdf({-0.3, 0, 0.4}), 0.5 - 0.1, 1e-15);
  EXPECT_NEAR(c.sdf({0.5, 0, 0}), -0.1, 1e-15);
}

TEST(SimSdf, RoundBoxIsExactInsideAndOutside) {
  const Eigen::Vector3d half(0.2, 0.1, 0.05);
  const double r = 0.01;
  const SdfPrimitive box =
      SdfPrimitive::round_box({0, 0, 0}, Eigen::Matrix3d::Identity(), half, r, 2);
  EXPECT_NEAR(box.sdf({0.5, 0, 0}), 0.3, 1e-15);
  EXPECT_NEAR(box.sdf({0, 0, 0}), -0.05, 1e-15);  // nearest face: z
  // Off a rounded corner: distance to the inner box's corner minus the rounding.
  const Eigen::Vector3d inner = half.array() - r;
  EXPECT_NEAR(box.sdf({0.3, 0.2, 0.0}), std::hypot(0.3 - inner.x(), 0.2 - inner.y()) - r, 1e-15);
  // Rotating box and point together changes nothing.
  const Eigen::Matrix3d R =
      Eigen::AngleAxisd(0.7, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix();
  const Eigen::Vector3d c(0.1, -0.2, 0.3);
  const SdfPrimitive rb = SdfPrimitive::round_box(c, R, half, r, 2);
  for (std::uint64_t k = 0; k < 200; ++k) {
    const Eigen::Vector3d p =
        random_point(k, Eigen::Vector3d::Constant(-0.4), Eigen::Vector3d::Constant(0.4));
    EXPECT_NEAR(rb.sdf(c + R * p), box.sdf(p), 1e-14);
  }
}

TEST(SimSdf, RoundConeMatchesBruteForceHullOfSpheres) {
  // The hull of two balls is the union of the linearly interpolated balls, so outside it the
  // distance is min over s of |p - c(s)| - r(s).
  const Eigen::Vector3d a(0, 0, 0), b(0.1, 0.02, 0.01);
  const double ra = 0.012, rb = 0.004;
  const SdfPrimitive cone = SdfPrimitive::round_cone(a, ra, b, rb, 1);
  int outside = 0;
  for (std::uint64_t k = 0; k < 400; ++k) {
    const Eigen::Vector3d p = random_point(k, {-0.04, -0.04, -0.04}, {0.14, 0.06, 0.05});
    double brute = 1e9;
    for (int i = 0; i <= 20000; ++i) {
      const double s = i / 20000.0;
      brute = std::min(brute, (p - (a + s * (b - a))).norm() - (ra + s * (rb - ra)));
    }
    const double d = cone.sdf(p);
    if (brute > 0) {
      ++outside;
      EXPECT_NEAR(d, brute, 2e-8) << "p " << p.transpose();
    } else {
      EXPECT_LE(d, 1e-12);
    }
  }
  EXPECT_GT(outside, 300);
}

TEST(SimSdf, RayIntersectionLandsOnTheSurface) {
  const SdfPrimitive box = SdfPrimitive::round_box(
      {0, 0, 0}, Eigen::AngleAxisd(0.3, Eigen::Vector3d::UnitZ()).toRotationMatrix(),
      {0.05, 0.02, 0.004}, 0.002, 2);
  const SdfPrimitive cap = SdfPrimitive::capsule({0, 0, 0}, {0.1, 0, 0}, 0.01, 1);
  double t;
  // Straight down onto the capsule's top.
  ASSERT_TRUE(cap.intersect({0.05, 0, 0.1}, {0, 0, -1}, 0, 1, &t));
  EXPECT_NEAR(t, 0.09, 1e-8);
  ASSERT_TRUE(box.intersect({0, 0, 0.1}, {0, 0, -1}, 0, 1, &t));
  EXPECT_NEAR(t, 0.1 - 0.004, 1e-8);
  EXPECT_FALSE(box.intersect({0, 0, 0.1}, {0, 0, 1}, 0, 1, &t));      // looking away
  EXPECT_FALSE(box.intersect({0, 0, 0.1}, {0, 0, -1}, 0, 0.05, &t));  // out of range
  // Oblique rays: the hit is on the surface and nothing of the solid lies before it.
  for (std::uint64_t k = 0; k < 300; ++k) {
    const Eigen::Vector3d o = random_point(k, {-0.1, -0.1, 0.03}, {0.1, 0.1, 0.08});
    const Eigen::Vector3d target =
        random_point(k + 1000, {-0.05, -0.02, -0.004}, {0.05, 0.02, 0.004});
    const Eigen::Vector3d d = (target - o).normalized();
    if (!box.intersect(o, d, 0, 1, &t)) continue;
    EXPECT_LT(std::fabs(box.sdf(o + t * d)), 1e-8);
    for (int i = 0; i < 100; ++i) EXPECT_GT(box.sdf(o + (t * i / 100.0) * d), 0.0);
  }
}

TEST(SimScene, DistanceIsExactOutsideTheAirplane) {
  SimSceneConfig cfg;
  cfg.tank_walls = false;
  const Scene scene(cfg, 1);
  const std::vector<TruthPoint> surface = scene.sample_surface(0.5e-3);
  std::vector<Eigen::Vector3d> object;
  for (const TruthPoint& p : surface)
    if (p.label != kLabelNone) object.push_back(p.position);
  ASSERT_GT(object.size(), 10000u);
  const Eigen::AlignedBox3d box = scene.objects_box();
  int checked = 0;
  for (std::uint64_t k = 0; k < 3000 && checked < 150; ++k) {
    const Eigen::Vector3d p = random_point(k, box.min(), box.max());
    const double d = scene.distance(p);
    // Keep points outside every solid that are nearer the airplane than the bed's top bound.
    if (scene.inside(p) || d > 0.01 || p.z() - d < scene.bed().max_height() + 1e-3) continue;
    double brute = 1e9;
    for (const Eigen::Vector3d& q : object) brute = std::min(brute, (p - q).norm());
    // The samples lie on the surface 0.5 mm apart: brute is an upper bound within ~0.4 mm.
    EXPECT_LE(d, brute + 1e-9);
    EXPECT_GT(d, brute - 0.4e-3);
    ++checked;
  }
  EXPECT_GE(checked, 100);
}

TEST(SimScene, BedDistanceApproximationError) {
  SimSceneConfig cfg;
  const Scene scene(cfg, 3);
  const GravelBed& bed = scene.bed();
  double worst_rel = 0;
  for (std::uint64_t k = 0; k < 60; ++k) {
    const Eigen::Vector3d c = random_point(k, {0.05, 0.05, 0}, {0.55, 0.35, 0});
    for (double off : {-1e-3, -0.3e-3, 0.3e-3, 1e-3}) {
      const Eigen::Vector3d p(c.x(), c.y(), bed.height(c.x(), c.y()) + off);
      // Brute force: nearest point of the height field on a 20 um grid within 1.5 mm.
      double brute = 1e9;
      for (int i = -75; i <= 75; ++i)
        for (int j = -75; j <= 75; ++j) {
          const double x = p.x() + i * 2e-5, y = p.y() + j * 2e-5;
          brute = std::min(brute, (p - Eigen::Vector3d(x, y, bed.height(x, y))).norm());
        }
      const double d = std::fabs(bed.signed_distance(p));
      worst_rel = std::max(worst_rel, std::fabs(d - brute) / brute);
      EXPECT_EQ(bed.signed_distance(p) < 0, off < 0);
    }
  }
  std::printf("[ bed distance ] worst relative error within 1 mm of the gravel: %.2f %%\n",
              100 * worst_rel);
  EXPECT_LT(worst_rel, 0.03);
}

TEST(SimScene, LabelsOfKnownParts) {
  SimSceneConfig cfg;
  const Scene scene(cfg, 1);
  const Eigen::Isometry3d T = airplane_frame(cfg);
  const double k = cfg.airplane_length_m / 0.175;
  auto at = [&](double x, double y, double z) { return T * (k * Eigen::Vector3d(x, y, z)); };
  EXPECT_EQ(scene.label_at(at(0.03, 0, 0.0225)), kLabelBody);         // just above the cabin
  EXPECT_EQ(scene.label_at(at(-0.02, -0.07, 0.018)), kLabelWing);     // above the right wing
  EXPECT_EQ(scene.label_at(at(-0.02, 0.07, 0.018)), kLabelWing);      // above the left wing
  EXPECT_EQ(scene.label_at(at(-0.082, 0, 0.046)), kLabelTail);        // over the fin's top
  EXPECT_EQ(scene.label_at(at(0.034, 0.036, 0.0095)), kLabelEngine);  // by the engine intake
  EXPECT_EQ(scene.label_at({0.05, 0.05, 0.04}), kLabelNone);          // over bare gravel
  EXPECT_STREQ(part_label_name(kLabelWing), "wing");
}

TEST(SimScene, CastHitsKnownSurfaces) {
  SimSceneConfig cfg;
  const Scene scene(cfg, 1);
  const Eigen::Isometry3d T = airplane_frame(cfg);
  const double k = cfg.airplane_length_m / 0.175;
  RayCast rc;
  // Straight down on the cabin: the fuselage's top, then the bed behind it (shadowed).
  const Eigen::Vector3d top = T * (k * Eigen::Vector3d(0.05, 0, 0.022));
  scene.cast(top + Eigen::Vector3d(0, 0, 0.05), {0, 0, -1}, 0, 0.2, &rc);
  ASSERT_TRUE(rc.first.hit);
  EXPECT_EQ(rc.first.kind, SurfaceKind::kObject);
  EXPECT_EQ(rc.first.label, kLabelBody);
  EXPECT_NEAR(rc.first.t, 0.05, 1e-8);
  EXPECT_GT(rc.first.normal.z(), 0.999);
  ASSERT_TRUE(rc.bed_behind.hit);
  EXPECT_NEAR(top.z() + 0.05 - rc.bed_behind.t, scene.bed().height(top.x(), top.y()), 1e-6);
  // Bare gravel: the bed height field, to a micrometre.
  scene.cast({0.1, 0.1, 0.1}, {0, 0, -1}, 0, 0.2, &rc);
  ASSERT_TRUE(rc.first.hit);
  EXPECT_EQ(rc.first.kind, SurfaceKind::kBed);
  EXPECT_EQ(rc.first.label, kLabelNone);
  EXPECT_NEAR(0.1 - rc.first.t, scene.bed().height(0.1, 0.1), 1e-6);
  EXPECT_FALSE(rc.bed_behind.hit);
  // Oblique rays onto the bed land on it.
  for (std::uint64_t i = 0; i < 200; ++i) {
    const Eigen::Vector3d o = random_point(i, {0.05, 0.05, 0.1}, {0.15, 0.35, 0.11});
    const double a = (i % 80) * kDeg, b = i * 0.37;
    const Eigen::Vector3d d(std::sin(a) * std::cos(b), std::sin(a) * std::sin(b), -std::cos(a));
    scene.cast(o, d, 0, 0.5, &rc);
    if (!rc.first.hit || rc.first.kind != SurfaceKind::kBed) continue;
    const Eigen::Vector3d p = o + rc.first.t * d;
    EXPECT_LT(std::fabs(p.z() - scene.bed().height(p.x(), p.y())), 1e-6);
    // Nothing before it: the ray stays above the gravel.
    for (int j = 1; j < 200; ++j) {
      const Eigen::Vector3d q = o + (rc.first.t * j / 200.0) * d;
      ASSERT_GT(q.z(), scene.bed().height(q.x(), q.y())) << "skipped a crossing, ray " << i;
    }
  }
  // Horizontally towards the x = 0 wall.
  scene.cast({0.1, 0.2, 0.1}, {-1, 0, 0}, 0, 1, &rc);
  ASSERT_TRUE(rc.first.hit);
  EXPECT_EQ(rc.first.kind, SurfaceKind::kWall);
  EXPECT_NEAR(rc.first.t, 0.1, 1e-12);
  EXPECT_NEAR(rc.first.normal.x(), 1.0, 1e-12);
}

TEST(SimScene, BedIsDeterministicBySeed) {
  SimSceneConfig cfg;
  const Scene a(cfg, 5), b(cfg, 5), c(cfg, 6);
  double diff = 0;
  for (std::uint64_t k = 0; k < 100; ++k) {
    const Eigen::Vector3d p = random_point(k, {0, 0, 0}, {0.6, 0.4, 0});
    EXPECT_EQ(a.bed().height(p.x(), p.y()), b.bed().height(p.x(), p.y()));
    diff = std::max(diff, std::fabs(a.bed().height(p.x(), p.y()) - c.bed().height(p.x(), p.y())));
    const double h = a.bed().height(p.x(), p.y());
    EXPECT_GE(h, a.bed().min_height());
    EXPECT_LE(h, a.bed().max_height());
  }
  EXPECT_GT(diff, 1e-4);
  // Bumps of a few millimetres around the mean thickness.
  EXPECT_NEAR(a.bed().max_height() - cfg.bed_thickness_m, 0.0049, 1e-9);
}

TEST(SimScene, SampledSurfaceLiesOnTheUnionSurface) {
  SimSceneConfig cfg;
  cfg.ship = true;
  const Scene scene(cfg, 2);
  const std::vector<TruthPoint> pts = scene.sample_surface(1e-3);
  int per_label[kPartLabelCount] = {0};
  double worst = 0;
  for (const TruthPoint& p : pts) {
    ASSERT_LT(p.label, kPartLabelCount);
    ++per_label[p.label];
    worst = std::max(worst, scene.distance(p.position));
  }
  EXPECT_LT(worst, 1e-7);
  for (int l = 0; l < kPartLabelCount; ++l) EXPECT_GT(per_label[l], 300) << part_label_name(l);
  // Bed (0.24 m^2) and walls (~0.23 m^2) at 1 mm: roughly one point per mm^2.
  EXPECT_GT(per_label[kLabelNone], 400000);
  EXPECT_LT(per_label[kLabelNone], 520000);
}

TEST(SimTruth, VisibleSurfaceIsOnTheSurfaceAndSeesTheAirplane) {
  SimConfig cfg = quick_sim_config();
  cfg.noise = false;
  const auto sim = Simulation::create(cfg);
  const std::vector<TruthPoint> vis = visible_surface(*sim, 128, 1e-3);
  ASSERT_GT(vis.size(), 5000u);
  int per_label[6] = {0};
  std::size_t relabelled = 0;
  for (const TruthPoint& p : vis) {
    ++per_label[p.label];
    ASSERT_LT(sim->scene().distance(p.position), 1e-5);
    // Exactly at a junction two surfaces tie; the nearest-surface label may pick the other.
    relabelled += sim->scene().label_at(p.position) != p.label;
  }
  EXPECT_LT(relabelled, vis.size() / 1000 + 1);
  for (int l = kLabelNone; l <= kLabelEngine; ++l)
    EXPECT_GT(per_label[l], 20) << part_label_name(l);
  // Deduplicated on the 1 mm grid: no two points share a cell.
  std::vector<std::tuple<long, long, long>> cells;
  for (const TruthPoint& p : vis)
    cells.emplace_back(std::lround(std::floor(p.position.x() / 1e-3)),
                       std::lround(std::floor(p.position.y() / 1e-3)),
                       std::lround(std::floor(p.position.z() / 1e-3)));
  std::sort(cells.begin(), cells.end());
  EXPECT_EQ(std::adjacent_find(cells.begin(), cells.end()), cells.end());
}

TEST(SimTruth, PlyIsBinaryLittleEndianWithLabels) {
  const std::vector<TruthPoint> pts = {{{0.1, 0.2, 0.3}, 1}, {{-1.5, 2.25, 0.0}, 4}};
  const std::string path = ::testing::TempDir() + "sim_truth_test.ply";
  write_truth_ply(path, pts, "truth_test: two points\nwith a newline");
  std::ifstream f(path, std::ios::binary);
  const std::string data((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
  const std::string header =
      "ply\nformat binary_little_endian 1.0\ncomment echosight simulator truth_test: two points "
      "with a newline\nelement vertex 2\nproperty float x\nproperty float y\nproperty float z\n"
      "property uchar label\nend_header\n";
  ASSERT_EQ(data.substr(0, header.size()), header);
  ASSERT_EQ(data.size(), header.size() + 2 * 13);
  float v[3];
  std::memcpy(v, data.data() + header.size() + 13, 12);
  EXPECT_EQ(v[0], -1.5f);
  EXPECT_EQ(v[1], 2.25f);
  EXPECT_EQ(v[2], 0.0f);
  EXPECT_EQ(static_cast<unsigned char>(data[header.size() + 12]), 1);
  EXPECT_EQ(static_cast<unsigned char>(data[header.size() + 25]), 4);
  std::remove(path.c_str());
  EXPECT_THROW(write_truth_ply("/nonexistent-dir/x.ply", pts, "x"), std::runtime_error);
}
