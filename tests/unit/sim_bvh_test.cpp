// BVH ray casts and nearest points against brute force over every triangle; the tessellated
// primitives lie on their exact SDF surfaces; user meshes, tilted and buried objects in the
// scene.
#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <limits>
#include <random>

#include "pipeline/sim/bvh.h"
#include "pipeline/sim/mesh_io.h"
#include "pipeline/sim/primitive_mesh.h"
#include "pipeline/sim/scene.h"
#include "pipeline/sim/scene_objects.h"

using namespace echosight;

namespace {
constexpr double kInf = std::numeric_limits<double>::infinity();

// Brute force: nearest hit over all faces (Moeller-Trumbore, same edge tolerance).
bool brute_hit(const TriangleMesh& m, const Eigen::Vector3d& o, const Eigen::Vector3d& d,
               double* t_best, std::uint32_t* face) {
  *t_best = kInf;
  for (std::size_t i = 0; i < m.faces.size(); ++i) {
    const Eigen::Vector3d a = m.vertices[m.faces[i][0]];
    const Eigen::Vector3d e1 = m.vertices[m.faces[i][1]] - a, e2 = m.vertices[m.faces[i][2]] - a;
    const Eigen::Vector3d p = d.cross(e2);
    const double det = e1.dot(p);
    if (det == 0) continue;
    const Eigen::Vector3d s = o - a;
    const double u = s.dot(p) / det;
    if (u < -1e-12 || u > 1 + 1e-12) continue;
    const Eigen::Vector3d q = s.cross(e1);
    const double v = d.dot(q) / det;
    if (v < -1e-12 || u + v > 1 + 1e-12) continue;
    const double t = e2.dot(q) / det;
    if (t >= 0 && t < *t_best) {
      *t_best = t;
      *face = static_cast<std::uint32_t>(i);
    }
  }
  return *t_best < kInf;
}

// Distance from p to triangle abc: the plane foot when it lies inside, else the nearest edge.
double brute_point_triangle(const Eigen::Vector3d& p, const Eigen::Vector3d& a,
                            const Eigen::Vector3d& b, const Eigen::Vector3d& c) {
  const Eigen::Vector3d n = (b - a).cross(c - a).normalized();
  const Eigen::Vector3d foot = p - n.dot(p - a) * n;
  const auto side = [&](const Eigen::Vector3d& u, const Eigen::Vector3d& v) {
    return (v - u).cross(foot - u).dot(n) >= 0;
  };
  if (side(a, b) && side(b, c) && side(c, a)) return (p - foot).norm();
  const auto seg = [&](const Eigen::Vector3d& u, const Eigen::Vector3d& v) {
    const double t = std::clamp((p - u).dot(v - u) / (v - u).squaredNorm(), 0.0, 1.0);
    return (p - (u + t * (v - u))).norm();
  };
  return std::min({seg(a, b), seg(b, c), seg(c, a)});
}

TriangleMesh airplane_mesh() {
  std::vector<SdfPrimitive> prims;
  add_airplane(Eigen::Isometry3d::Identity(), 0.175, &prims);
  TriangleMesh m;
  for (const SdfPrimitive& p : prims) m.append(tessellate_primitive(p, 1e-4));
  return m;
}

std::string temp_dir() {
  const auto p =
      std::filesystem::temp_directory_path() / ("echosight_bvh_" + std::to_string(::getpid()));
  std::filesystem::create_directories(p);
  return p.string();
}

// An ASCII PLY cube of side `a` (mm), corner at the origin, face labels 11 (top) and 12.
std::string write_cube_ply(double a) {
  const std::string path = temp_dir() + "/cube.ply";
  std::ofstream f(path);
  f << "ply\nformat ascii 1.0\nelement vertex 8\nproperty float x\nproperty float y\n"
       "property float z\nelement face 6\nproperty list uchar int vertex_indices\n"
       "property uchar label\nend_header\n";
  for (int i = 0; i < 8; ++i)
    f << a * (i & 1) << " " << a * ((i >> 1) & 1) << " " << a * (i >> 2) << "\n";
  f << "4 0 2 3 1 12\n4 4 5 7 6 11\n4 0 1 5 4 12\n4 2 6 7 3 12\n4 0 4 6 2 12\n4 1 3 7 5 12\n";
  return path;
}
}  // namespace

TEST(SimBvh, RayHitsAgreeWithBruteForceOnRandomRays) {
  const TriangleMesh m = airplane_mesh();
  const Bvh bvh(m);
  ASSERT_GT(m.faces.size(), 2000u);
  EXPECT_LE(bvh.depth(), 60);
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> U(-1, 1);
  int hits = 0;
  for (int i = 0; i < 3000; ++i) {
    // Origins around the airplane, directions at random, half of them aimed at it.
    const Eigen::Vector3d o(0.12 * U(rng), 0.12 * U(rng), 0.06 + 0.05 * U(rng));
    Eigen::Vector3d d(U(rng), U(rng), U(rng));
    if (i % 2) d = Eigen::Vector3d(0.08 * U(rng), 0.08 * U(rng), 0.015 + 0.01 * U(rng)) - o;
    d.normalize();
    double tb;
    std::uint32_t fb = 0;
    const bool want = brute_hit(m, o, d, &tb, &fb);
    BvhHit h;
    const bool got = bvh.intersect(o, d, 0, kInf, &h);
    ASSERT_EQ(got, want) << "ray " << i;
    if (!want) continue;
    ++hits;
    EXPECT_NEAR(h.t, tb, 1e-12) << "ray " << i;
  }
  EXPECT_GT(hits, 500);
  // A limited range stops at t_max.
  BvhHit h;
  EXPECT_FALSE(bvh.intersect(Eigen::Vector3d(0, 0, 0.2), -Eigen::Vector3d::UnitZ(), 0, 0.1, &h));
  EXPECT_TRUE(bvh.intersect(Eigen::Vector3d(0, 0, 0.2), -Eigen::Vector3d::UnitZ(), 0, 0.2, &h));
}

TEST(SimBvh, ClosestPointAndParityAgreeWithBruteForce) {
  const TriangleMesh m = airplane_mesh();
  const Bvh bvh(m);
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> U(-1, 1);
  for (int i = 0; i < 300; ++i) {
    const Eigen::Vector3d p(0.1 * U(rng), 0.1 * U(rng), 0.02 + 0.03 * U(rng));
    double brute = kInf;
    for (const auto& f : m.faces)
      brute = std::min(
          brute, brute_point_triangle(p, m.vertices[f[0]], m.vertices[f[1]], m.vertices[f[2]]));
    std::uint32_t face = 0;
    Eigen::Vector3d q;
    const double d = bvh.closest(p, kInf, &face, &q);
    EXPECT_NEAR(d, brute, 1e-12);
    EXPECT_NEAR((q - p).norm(), d, 1e-12);
  }
  // A closed single primitive: parity says inside exactly when the SDF does.
  const SdfPrimitive cap =
      SdfPrimitive::capsule(Eigen::Vector3d(0, 0, 0), Eigen::Vector3d(0.05, 0, 0), 0.01, 1);
  const TriangleMesh cm = tessellate_primitive(cap, 1e-5);
  const Bvh cb(cm);
  const Eigen::Vector3d dir = Eigen::Vector3d(0.27, 0.53, 0.80).normalized();
  for (int i = 0; i < 500; ++i) {
    const Eigen::Vector3d p(0.03 + 0.05 * U(rng), 0.02 * U(rng), 0.02 * U(rng));
    const double s = cap.sdf(p);
    if (std::fabs(s) < 1e-4) continue;
    EXPECT_EQ(cb.crossings(p, dir) % 2 == 1, s < 0) << p.transpose();
  }
}

TEST(SimBvh, TessellatedPrimitivesLieOnTheirSdfWithinTolerance) {
  std::vector<SdfPrimitive> prims;
  add_airplane(Eigen::Isometry3d::Identity(), 0.175, &prims);
  add_ship(Eigen::Isometry3d::Identity(), 0.12, &prims);
  for (const double tol : {1e-4, 1e-5}) {
    for (const SdfPrimitive& p : prims) {
      const TriangleMesh m = tessellate_primitive(p, tol);
      double worst_vertex = 0, worst_mid = 0, vol = 0;
      for (const Eigen::Vector3d& v : m.vertices)
        worst_vertex = std::max(worst_vertex, std::fabs(p.sdf(v)));
      for (const auto& f : m.faces) {
        const Eigen::Vector3d a = m.vertices[f[0]], b = m.vertices[f[1]], c = m.vertices[f[2]];
        worst_mid = std::max(worst_mid, std::fabs(p.sdf((a + b + c) / 3)));
        vol += a.dot(b.cross(c)) / 6;
      }
      EXPECT_LT(worst_vertex, 1e-12);
      EXPECT_LT(worst_mid, 2 * tol);  // chords in two directions
      EXPECT_GT(vol, 0);              // outward winding
    }
  }
}

TEST(SimBvh, MeshAndSdfRayCastsAgree) {
  SimSceneConfig sdf_cfg;
  sdf_cfg.ship = true;
  sdf_cfg.objects_as_meshes = false;
  SimSceneConfig mesh_cfg = sdf_cfg;
  mesh_cfg.objects_as_meshes = true;
  const Scene a(sdf_cfg, 1), b(mesh_cfg, 1);
  EXPECT_EQ(a.triangle_count(), 0u);
  EXPECT_GT(b.triangle_count(), 10000u);
  std::printf("[ mesh ] airplane %zu + ship %zu triangles, BVH %zu nodes, depth %d\n",
              b.meshes()[0].mesh.size(), b.meshes()[1].mesh.size(), b.meshes()[0].bvh.node_count(),
              b.meshes()[0].bvh.depth());
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> U(-1, 1);
  int objects = 0, agree = 0;
  for (int i = 0; i < 4000; ++i) {
    const Eigen::AlignedBox3d& box = b.objects_box();
    const Eigen::Vector3d target =
        box.min() + (0.5 * (Eigen::Vector3d(U(rng), U(rng), U(rng)).array() + 1) *
                     (box.max() - box.min()).array())
                        .matrix();
    const Eigen::Vector3d o = target + Eigen::Vector3d(0.05 * U(rng), 0.05 * U(rng), 0.08);
    const Eigen::Vector3d d = (target - o).normalized();
    RayCast ra, rb;
    a.cast(o, d, 0, 0.3, &ra);
    b.cast(o, d, 0, 0.3, &rb);
    ASSERT_EQ(ra.first.hit, rb.first.hit);
    if (ra.first.kind != SurfaceKind::kObject && rb.first.kind != SurfaceKind::kObject) continue;
    ++objects;
    // Both converge to |sdf| < 1e-8 (t within 1e-8 / cos); rays grazing a silhouette may
    // differ by the tessellation.
    if (ra.first.kind == rb.first.kind && std::fabs(ra.first.t - rb.first.t) < 1e-7 &&
        ra.first.label == rb.first.label && ra.first.object == rb.first.object)
      ++agree;
    else
      std::printf("[ differ ] kind %d/%d label %d/%d t %.9f/%.9f cos %.3f\n",
                  static_cast<int>(ra.first.kind), static_cast<int>(rb.first.kind), ra.first.label,
                  rb.first.label, ra.first.t, rb.first.t, ra.first.normal.dot(d));
  }
  EXPECT_GT(objects, 500);
  EXPECT_GT(agree, objects * 0.995) << agree << " of " << objects;
}

TEST(SimBvh, UserMeshRestsOnTheBedWithItsLabelsAndTruth) {
  SimSceneConfig cfg;
  cfg.airplane = false;
  SimMeshObject mo;
  mo.path = write_cube_ply(20);  // 20 mm cube
  mo.scale = 1e-3;
  mo.x_m = 0.2;
  mo.y_m = 0.15;
  mo.sink_m = 0.005;
  cfg.meshes.push_back(mo);
  const Scene s(cfg, 1);
  ASSERT_EQ(s.meshes().size(), 1u);
  const double top = cfg.bed_thickness_m - 0.005 + 0.020;
  RayCast rc;
  s.cast(Eigen::Vector3d(0.21, 0.16, 0.1), -Eigen::Vector3d::UnitZ(), 0, 0.2, &rc);
  ASSERT_TRUE(rc.first.hit);
  EXPECT_EQ(rc.first.kind, SurfaceKind::kObject);
  EXPECT_NEAR(rc.first.t, 0.1 - top, 1e-9);
  EXPECT_EQ(rc.first.label, 11);
  EXPECT_EQ(rc.first.object, kObjectFirstMesh);
  EXPECT_NEAR(rc.first.normal.z(), 1.0, 1e-12);
  // Distance, sign and label of the nearest surface.
  EXPECT_NEAR(s.signed_distance(Eigen::Vector3d(0.21, 0.16, top + 0.003)), 0.003, 1e-9);
  EXPECT_LT(s.signed_distance(Eigen::Vector3d(0.21, 0.16, top - 0.003)), 0);
  EXPECT_EQ(s.label_at(Eigen::Vector3d(0.21, 0.16, top + 0.001)), 11);
  EXPECT_EQ(s.object_at(Eigen::Vector3d(0.21, 0.16, top + 0.001)), kObjectFirstMesh);
  EXPECT_GE(s.objects_box().max().z(), top - 1e-9);
  // Surface samples: on the cube, none under the gravel (5 mm buried), labelled.
  int on_cube = 0, top_pts = 0;
  for (const TruthPoint& p : s.sample_surface(1e-3)) {
    if (p.object != kObjectFirstMesh) continue;
    ++on_cube;
    EXPECT_GE(p.position.z(), s.bed().height(p.position.x(), p.position.y()) - 1e-9);
    EXPECT_LT(s.distance(p.position), 1e-9);
    if (p.label == 11) ++top_pts;
  }
  EXPECT_GT(top_pts, 300);  // 400 mm^2 at 1 mm
  EXPECT_LT(top_pts, 1000);
  EXPECT_GT(on_cube, 1000);
  // A broken path is a MeshError naming it.
  cfg.meshes[0].path = temp_dir() + "/missing.stl";
  EXPECT_THROW(Scene bad(cfg, 1), MeshError);
  // The millimetre cube without its scale is 20 m across: refused, naming the key to set.
  cfg.meshes[0].path = mo.path;
  cfg.meshes[0].scale = 1;
  try {
    const Scene big(cfg, 1);
    ADD_FAILURE() << "a 20 m mesh in a 0.6 m tank was accepted";
  } catch (const MeshError& e) {
    EXPECT_NE(std::string(e.what()).find("sim.scene.mesh_0.scale = 0.001"), std::string::npos)
        << e.what();
  }
}

TEST(SimBvh, TiltedAndBuriedAirplaneRestsOnTheBed) {
  for (const double roll : {0.0, 20.0}) {
    SimSceneConfig cfg;
    cfg.airplane_roll_deg = roll;
    cfg.airplane_pitch_deg = roll / 2;
    cfg.airplane_sink_m = 0.008;  // partly buried
    const Scene s(cfg, 1);
    double low = kInf;
    for (std::size_t i = 0; i < s.primitives().size(); ++i) {
      Eigen::Vector3d lo, hi;
      const SdfPrimitive& p = s.primitives()[i];
      // The lowest surface point: march the SDF down from above each primitive's bottom.
      p.bounds(&lo, &hi);
      for (double x = lo.x(); x <= hi.x(); x += 5e-4)
        for (double y = lo.y(); y <= hi.y(); y += 5e-4) {
          double t;
          if (p.intersect(Eigen::Vector3d(x, y, lo.z() - 0.01), Eigen::Vector3d::UnitZ(), 0, 1, &t))
            low = std::min(low, lo.z() - 0.01 + t);
        }
    }
    EXPECT_NEAR(low, cfg.bed_thickness_m - 0.008, 2e-4) << "roll " << roll;
    // Buried parts are not in the truth; what is visible lies above the gravel.
    int buried = 0;
    for (const TruthPoint& p : s.sample_surface(1e-3))
      if (p.object == kObjectAirplane &&
          p.position.z() < s.bed().height(p.position.x(), p.position.y()))
        ++buried;
    EXPECT_EQ(buried, 0);
  }
}
