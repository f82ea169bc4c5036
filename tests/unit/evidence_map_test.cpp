// The evidence map (issue #22): clamped log-odds per voxel, hits raise it once per frame, beams
// passing through lower it once per frame (RayCarver), only voxels at or above the threshold
// are output; the beam that found a surface never carves it, nor does a beam that only cuts a
// voxel's corner; bad rays never carve.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <stdexcept>
#include <vector>

#include "pipeline/echo/back_projector.h"
#include "pipeline/voxel/cluster_filter.h"
#include "pipeline/voxel/ray_carver.h"
#include "pipeline/voxel/voxel_hash.h"

using namespace echosight;

namespace evidence_test {

BeamRay ray(float x0, float y0, float z0, float x1, float y1, float z1, bool hit) {
  BeamRay r;
  r.start[0] = x0, r.start[1] = y0, r.start[2] = z0;
  r.end[0] = x1, r.end[1] = y1, r.end[2] = z1;
  r.hit = hit ? 1 : 0;
  return r;
}

// A point at (x, y, z) in `frame`.
void hit(VoxelHash* h, float x, float y, float z, std::uint32_t frame) {
  PointXYZI p{x, y, z, 100.f};
  h->insert_batch(&p, 1, frame);
}

// The mechanism's figures below assume these (the defaults' turbid-water cues are tested on
// scans: docs/accuracy.md).
OccupancyParams mechanism() {
  OccupancyParams o;
  o.threshold = 0.0f;
  o.carve_radius_m = 0.0005;
  o.min_cluster = 1;
  return o;
}

}  // namespace evidence_test

using evidence_test::hit;
using evidence_test::ray;

TEST(EvidenceMap, ATransientEchoCrossedByLaterBeamsFadesButStaysStored) {
  OccupancyParams o = evidence_test::mechanism();  // hit 0.85, miss -0.4, threshold 0
  VoxelHash h(1024, 0.001, 0.75, o);
  RayCarver c(o, 0.001);
  hit(&h, 0.0105f, 0.0005f, 0.0505f, 1);  // a particle 50 mm below the probe
  ASSERT_EQ(h.output_size(), 1u);
  EXPECT_EQ(h.confirmed(), 1u);
  // Later frames: a beam straight down through it to the bed at 100 mm.
  const BeamRay down = ray(0.0105f, 0.0005f, 0.0f, 0.0105f, 0.0005f, 0.1f, true);
  c.carve(&h, &down, 1, 2);
  EXPECT_NEAR(h.stored(0).log_odds, 0.45f, 1e-6);
  EXPECT_EQ(h.output_size(), 1u) << "one miss does not outweigh one hit";
  c.carve(&h, &down, 1, 2);
  EXPECT_NEAR(h.stored(0).log_odds, 0.45f, 1e-6) << "one miss per frame";
  c.carve(&h, &down, 1, 3);
  c.carve(&h, &down, 1, 4);
  EXPECT_NEAR(h.stored(0).log_odds, -0.35f, 1e-6);
  EXPECT_EQ(h.output_size(), 0u);
  EXPECT_EQ(h.size(), 1u) << "kept in the map";
  EXPECT_EQ(h.faded(), 1u);
  std::vector<Voxel> out(h.size() + 1);
  EXPECT_EQ(h.copy_to(out.data()), 0u) << "left out of the outputs";
  for (int f = 5; f < 40; ++f) c.carve(&h, &down, 1, static_cast<std::uint32_t>(f));
  EXPECT_FLOAT_EQ(h.stored(0).log_odds, o.clamp_min) << "clamped";
  // Seen again, repeatedly: it comes back (a voxel can always change its mind).
  for (std::uint32_t f = 40; f < 44; ++f) hit(&h, 0.0105f, 0.0005f, 0.0505f, f);
  EXPECT_EQ(h.output_size(), 1u);
  EXPECT_EQ(h.confirmed(), 2u);
  EXPECT_EQ(c.totals().voxel_updates, 38u);
}

TEST(EvidenceMap, HitsCountOncePerFrameAndClamp) {
  OccupancyParams o = evidence_test::mechanism();
  VoxelHash h(1024, 0.001, 0.75, o);
  for (int i = 0; i < 5; ++i) hit(&h, 0.0005f, 0.0005f, 0.0005f, 7);
  EXPECT_FLOAT_EQ(h.stored(0).log_odds, o.hit);
  EXPECT_EQ(h.stored(0).count, 5u) << "every point still goes into the mean";
  for (std::uint32_t f = 8; f < 20; ++f) hit(&h, 0.0005f, 0.0005f, 0.0005f, f);
  EXPECT_FLOAT_EQ(h.stored(0).log_odds, o.clamp_max);
  PointXYZI p{0.0005f, 0.0005f, 0.0005f, 1.f};
  h.insert_batch(&p, 1, 21);
  EXPECT_NEAR(p.confidence, 1.0 / (1.0 + std::exp(-o.clamp_max)), 1e-6)
      << "each point carries its voxel's confidence";
}

TEST(EvidenceMap, TheBeamThatFoundASurfaceNeverCarvesIt) {
  OccupancyParams o = evidence_test::mechanism();
  VoxelHash h(1024, 0.001, 0.75, o);
  RayCarver c(o, 0.001);
  // A surface point at 60 mm; beams of later frames end on it, or 2 mm beyond it (within the
  // margin: the echo's own axial extent).
  hit(&h, 0.0005f, 0.0005f, 0.0600f, 1);
  const BeamRay on = ray(0.0005f, 0.0005f, 0.f, 0.0005f, 0.0005f, 0.0600f, true);
  const BeamRay beyond = ray(0.0005f, 0.0005f, 0.f, 0.0005f, 0.0005f, 0.0620f, true);
  for (std::uint32_t f = 2; f < 12; ++f) {
    c.carve(&h, &on, 1, f);
    c.carve(&h, &beyond, 1, f);
  }
  EXPECT_FLOAT_EQ(h.stored(0).log_odds, o.hit);
  EXPECT_EQ(c.totals().voxel_updates, 0u);
  // A beam with no echo that runs through it does carve it: nothing was there.
  const BeamRay through = ray(0.0005f, 0.0005f, 0.f, 0.0005f, 0.0005f, 0.0620f, false);
  c.carve(&h, &through, 1, 12);
  EXPECT_EQ(c.totals().voxel_updates, 1u);
}

TEST(EvidenceMap, ABeamCuttingAVoxelsCornerOrGrazingASurfaceDoesNotCarveIt) {
  OccupancyParams o = evidence_test::mechanism();  // carve_radius_m 0.5 mm
  VoxelHash h(1024, 0.001, 0.75, o);
  RayCarver c(o, 0.001);
  // A surface point near one face of its voxel; a grazing beam runs through the same voxel
  // 0.8 mm above the point (still inside the voxel), ending far away.
  hit(&h, 0.0101f, 0.0001f, 0.0301f, 1);
  const BeamRay grazing = ray(0.f, 0.0009f, 0.0301f, 0.05f, 0.0009f, 0.0301f, true);
  c.carve(&h, &grazing, 1, 2);
  EXPECT_EQ(c.totals().voxel_updates, 0u);
  EXPECT_EQ(c.totals().voxels_visited, 48u) << "the DDA walked the beam up to its margin";
  // The same beam through the point itself carves it.
  const BeamRay straight = ray(0.f, 0.0001f, 0.0301f, 0.05f, 0.0001f, 0.0301f, true);
  c.carve(&h, &straight, 1, 3);
  EXPECT_EQ(c.totals().voxel_updates, 1u);
}

TEST(EvidenceMap, AVoxelHitInAFrameIsNotCarvedByThatFramesBeams) {
  OccupancyParams o = evidence_test::mechanism();
  VoxelHash h(1024, 0.001, 0.75, o);
  RayCarver c(o, 0.001);
  hit(&h, 0.0005f, 0.0005f, 0.0305f, 4);
  const BeamRay through = ray(0.0005f, 0.0005f, 0.f, 0.0005f, 0.0005f, 0.08f, false);
  c.carve(&h, &through, 1, 4);
  EXPECT_FLOAT_EQ(h.stored(0).log_odds, o.hit) << "its own frame's echo wins (as OctoMap)";
  c.carve(&h, &through, 1, 5);
  EXPECT_FLOAT_EQ(h.stored(0).log_odds, o.hit + o.miss);
}

TEST(EvidenceMap, TheDdaVisitsExactlyTheVoxelsOnTheRay) {
  OccupancyParams o = evidence_test::mechanism();
  VoxelHash h(1024, 0.001, 0.75, o);
  RayCarver c(o, 0.001);
  // 10.0 mm along +x from the middle of a voxel: voxels 0..10 (11), no echo.
  const BeamRay r = ray(0.0005f, 0.0005f, 0.0005f, 0.0105f, 0.0005f, 0.0005f, false);
  const CarveCounts k = c.carve(&h, &r, 1, 1);
  EXPECT_EQ(k.rays, 1u);
  EXPECT_EQ(k.voxels_visited, 11u);
  // A diagonal in the xy plane crossing 3 voxels in x and 3 in y: 1 + 3 + 3 voxels.
  const BeamRay d = ray(0.0002f, 0.0001f, 0.0005f, 0.0032f, 0.0031f, 0.0005f, false);
  EXPECT_EQ(c.carve(&h, &d, 1, 2).voxels_visited, 7u);
  // Negative coordinates and directions.
  const BeamRay n = ray(-0.0005f, -0.0005f, -0.0005f, -0.0055f, -0.0005f, -0.0005f, false);
  EXPECT_EQ(c.carve(&h, &n, 1, 3).voxels_visited, 6u);
}

TEST(EvidenceMap, NonFiniteRaysNeverCarveAndLongOnesAreClipped) {
  OccupancyParams o = evidence_test::mechanism();
  o.max_ray_m = 0.05;
  VoxelHash h(1024, 0.001, 0.75, o);
  RayCarver c(o, 0.001);
  hit(&h, 0.0005f, 0.0005f, 0.0105f, 1);
  const float nan = std::numeric_limits<float>::quiet_NaN();
  const float inf = std::numeric_limits<float>::infinity();
  const BeamRay bad[] = {ray(nan, 0, 0, 0, 0, 0.1f, false), ray(0, 0, 0, 0, 0, inf, false),
                         ray(0.0005f, 0.0005f, 0, 0.0005f, 0.0005f, nan, true)};
  const CarveCounts k = c.carve(&h, bad, 3, 2);
  EXPECT_EQ(k.rays_non_finite, 3u);
  EXPECT_EQ(k.rays, 0u);
  EXPECT_EQ(k.voxels_visited, 0u);
  EXPECT_FLOAT_EQ(h.stored(0).log_odds, o.hit);
  // 10 m long: clipped to 50 mm (51 voxels), still carves the voxel on the way.
  const BeamRay far = ray(0.0005f, 0.0005f, 0.f, 0.0005f, 0.0005f, 10.f, false);
  const CarveCounts f = c.carve(&h, &far, 1, 3);
  EXPECT_EQ(f.rays_clipped, 1u);
  EXPECT_LE(f.voxels_visited, 51u);
  EXPECT_EQ(f.voxel_updates, 1u);
  // Leaving the key range (+-1048 m at 1 mm): clipped there, no wrap-around.
  OccupancyParams wide = o;
  wide.max_ray_m = 100;
  RayCarver cw(wide, 0.001);
  const BeamRay edge = ray(1048.5f, 0.f, 0.f, 1049.5f, 0.f, 0.f, false);
  const CarveCounts e = cw.carve(&h, &edge, 1, 4);
  EXPECT_EQ(e.rays_clipped, 1u);
  EXPECT_LT(e.voxels_visited, 200u);
}

TEST(EvidenceMap, WithOccupancyOffEveryVoxelIsOutput) {
  OccupancyParams o = evidence_test::mechanism();
  o.enabled = false;
  VoxelHash h(1024, 0.001, 0.75, o);
  hit(&h, 0.0005f, 0.0005f, 0.0005f, 1);
  Voxel* v = h.lookup(h.stored(0).key);
  ASSERT_NE(v, nullptr);
  for (std::uint32_t f = 2; f < 20; ++f) h.apply_miss(v, f);
  EXPECT_EQ(h.output_size(), 1u);
  EXPECT_TRUE(h.is_output(*v));
}

TEST(EvidenceMap, BackProjectorGivesEveryBeamARayEndingAtItsEchoOrItsSearchEnd) {
  FanGeometry fan;
  const int beams = 8;
  BackProjector bp(fan, beams, Eigen::Affine3d(Eigen::Scaling(0.0002, 0.0002, 0.0002)),
                   Eigen::Isometry3d::Identity());
  std::vector<float> r0(beams, 10.f), r1(beams, 500.f);
  r0[7] = 1.f, r1[7] = 0.f;  // a beam that searches nothing
  bp.enable_rays(r0.data(), r1.data());
  static EchoBatchMsg e;
  static PointBatchMsg p;
  e.header = FrameHeader{};
  e.header.count = 2;
  e.echoes[0] = Echo{2, 100.f, 0.f, 200.f};
  e.echoes[1] = Echo{5, 300.f, 0.f, 200.f};
  ASSERT_EQ(bp.project(e, &p), 2u);
  ASSERT_EQ(p.ray_count, 7u);
  for (std::uint32_t i = 0; i < p.ray_count; ++i) {
    const BeamRay& r = p.rays[i];
    const bool echo_beam = i == 2 || i == 5;
    EXPECT_EQ(r.hit, echo_beam ? 1u : 0u) << i;
    const double len =
        std::sqrt(std::pow(r.end[0] - r.start[0], 2) + std::pow(r.end[1] - r.start[1], 2) +
                  std::pow(r.end[2] - r.start[2], 2));
    const double want_px = (i == 2 ? 100.0 : i == 5 ? 300.0 : 500.0) - 10.0;
    EXPECT_NEAR(len, want_px * 0.0002, 1e-6) << i;
  }
  EXPECT_FLOAT_EQ(p.rays[2].end[0], p.points[0].x);
  EXPECT_FLOAT_EQ(p.rays[5].end[2], p.points[1].z);
}

TEST(EvidenceMap, BlockBitsNeverHideAStoredVoxel) {
  VoxelHash h(1 << 12, 0.001, 0.75);
  std::uint32_t f = 0;
  for (int i = -40; i < 40; i += 3)
    for (int j = -40; j < 40; j += 7) hit(&h, 0.001f * i + 0.0002f, 0.001f * j, 0.0305f, ++f);
  for (std::size_t i = 0; i < h.size(); ++i) {
    std::int64_t x, y, z;
    VoxelHash::unpack_key(h.stored(i).key, &x, &y, &z);
    EXPECT_TRUE(h.block_may_hold(x, y, z)) << i;
  }
  // Far from every point: (almost) every block says empty (a collision may say otherwise).
  int claimed = 0;
  for (int k = 0; k < 1000; ++k) claimed += h.block_may_hold(4 * k, 5000, -9000);
  EXPECT_LT(claimed, 50);
}

TEST(EvidenceMap, TheClusterCueKeepsClustersAndDropsStreaks) {
  // A 10 x 10 patch of surface (one connected cluster), a 3-voxel streak (a particle seen in
  // three frames) and a lone voxel, all output voxels.
  std::vector<Voxel> v;
  const auto add = [&v](std::int64_t x, std::int64_t y, std::int64_t z) {
    Voxel a;
    ASSERT_TRUE(VoxelHash::pack_key(x, y, z, &a.key));
    v.push_back(a);
  };
  for (int x = 0; x < 10; ++x)
    for (int y = 0; y < 10; ++y) add(x, y, (x + y) / 4);  // a sloped patch: diagonal links too
  for (int k = 0; k < 3; ++k) add(40, 40 + k, 20);
  add(-30, 5, 7);
  ClusterFilter five(v.size(), 5);
  ASSERT_EQ(five.apply(v.data(), v.size()), 100u);
  EXPECT_EQ(five.left_out(), 4u);
  for (std::size_t i = 0; i < 100; ++i) EXPECT_EQ(five.kept()[i], i) << "in order";
  ClusterFilter three(v.size(), 3);
  EXPECT_EQ(three.apply(v.data(), v.size()), 103u) << "the streak is a cluster of 3";
  ClusterFilter off(v.size(), 1);
  EXPECT_EQ(off.apply(v.data(), v.size()), v.size());
  // Reused: the tables are cleared between calls.
  EXPECT_EQ(five.apply(v.data() + 100, 4), 0u);
  EXPECT_EQ(five.apply(v.data(), v.size()), 100u);
  // On a map: only output voxels count (a faded voxel neither counts nor links).
  OccupancyParams o = evidence_test::mechanism();
  VoxelHash h(1024, 0.001, 0.75, o);
  for (int x = 0; x < 6; ++x) hit(&h, 0.001f * x + 0.0005f, 0.0005f, 0.0005f, 1);
  Voxel* middle = h.lookup(h.stored(2).key);
  for (std::uint32_t f = 2; f < 6; ++f) h.apply_miss(middle, f);  // faded: splits 2 + 3
  ClusterFilter map_filter(h.max_voxels(), 3);
  ASSERT_EQ(map_filter.apply_map(h), 3u);
  EXPECT_EQ(map_filter.kept()[0], 3u) << "indices into stored()";
}

TEST(EvidenceMap, ThePersistenceCueDropsATrailThatNoFrameSawTwice) {
  // A static patch seen while the slice passes over it (each voxel hit by frames f, f+1, f+2)
  // and a fish's trail of the same size beside it: as the fish moves, each voxel of its trail is
  // hit by one frame only, the next voxel by the next frame. The size cue keeps both; the
  // persistence cue keeps the patch alone.
  std::vector<Voxel> v;
  const auto add = [&v](std::int64_t x, std::int64_t y, std::uint32_t first, std::uint32_t last) {
    Voxel a;
    ASSERT_TRUE(VoxelHash::pack_key(x, y, 0, &a.key));
    a.first_frame = first;
    a.last_frame = last;
    v.push_back(a);
  };
  for (int x = 0; x < 10; ++x)
    for (int y = 0; y < 10; ++y) add(x, y, 10 + x, 12 + x);  // the patch: spans of 2 frames
  for (int x = 0; x < 10; ++x)
    for (int y = 0; y < 10; ++y) add(30 + x, y, 50 + x, 50 + x + (y == 0));  // the trail
  ClusterFilter size_only(v.size(), 5);
  EXPECT_EQ(size_only.apply(v.data(), v.size()), 200u);
  const ClusterCue cue{.min_cluster = 5, .min_persistent = 20, .persistent_frames = 2};
  ClusterFilter persistence(v.size(), cue);
  ASSERT_EQ(persistence.apply(v.data(), v.size()), 100u);
  for (std::size_t i = 0; i < 100; ++i) EXPECT_EQ(persistence.kept()[i], i);
  EXPECT_EQ(persistence.left_out(), 100u);
  EXPECT_EQ(persistence.left_out_transient(), 100u) << "a large cluster, left out as transient";
  // Persistence counts per cluster: 19 persistent voxels are one too few, 20 are enough,
  // wherever they sit in it.
  for (int k = 0; k < 19; ++k) v[100 + 5 * k].last_frame = v[100 + 5 * k].first_frame + 2;
  EXPECT_EQ(persistence.apply(v.data(), v.size()), 100u);
  v[199].last_frame = v[199].first_frame + 5;
  EXPECT_EQ(persistence.apply(v.data(), v.size()), 200u);
  EXPECT_EQ(persistence.left_out_transient(), 0u);
  // persistent_frames = 3: the patch's spans of 2 no longer count.
  ClusterFilter longer(v.size(),
                       ClusterCue{.min_cluster = 1, .min_persistent = 20, .persistent_frames = 3});
  EXPECT_EQ(longer.apply(v.data(), v.size()), 0u) << "the trail has 1 span >= 3, the patch none";
  // The cue also works with the size cue off (min_cluster 1), and refuses nonsense.
  EXPECT_THROW(ClusterFilter(10, ClusterCue{.min_cluster = 1, .min_persistent = -1}),
               std::invalid_argument);
  EXPECT_THROW(
      ClusterFilter(10, ClusterCue{.min_cluster = 1, .min_persistent = 1, .persistent_frames = 0}),
      std::invalid_argument);
}

TEST(EvidenceMap, ClusterCueFollowsTheOccupancyParams) {
  OccupancyParams o;
  EXPECT_FALSE(cluster_cue(o).on()) << "both cues off by default";
  o.min_persistent = 20;
  EXPECT_TRUE(cluster_cue(o).on());
  EXPECT_EQ(cluster_cue(o).min_persistent, 20);
  o.enabled = false;
  EXPECT_FALSE(cluster_cue(o).on()) << "no evidence map: every voxel is output";
}

// The grazing cue: a beam running along a surface seen lately carves none of it; a beam across
// a surface or through particles, or along a surface nobody saw for graze_recent_frames,
// carves as before.
TEST(EvidenceMap, TheGrazingCueSparesASurfaceABeamRunsAlongButNotOneItCrosses) {
  OccupancyParams o = evidence_test::mechanism();
  ASSERT_EQ(o.graze_run, 2) << "the default";
  VoxelHash h(4096, 0.001, 0.75, o);
  RayCarver c(o, 0.001);
  // A flat surface at z = 30.5 mm, 40 voxels along x, and two particles 5 mm apart on a line.
  for (int i = 0; i < 40; ++i)
    hit(&h, 0.0005f + 0.001f * static_cast<float>(i), 0.0005f, 0.0305f, 1);
  hit(&h, 0.0505f, 0.0005f, 0.0105f, 1);
  hit(&h, 0.0505f, 0.0005f, 0.0155f, 1);
  ASSERT_EQ(h.size(), 42u);
  // A beam of a freehand probe running along the surface (no echo up to its end): spared.
  const BeamRay along = ray(-0.005f, 0.0005f, 0.0305f, 0.045f, 0.0005f, 0.0305f, false);
  c.carve(&h, &along, 1, 2);
  EXPECT_EQ(c.totals().voxel_updates, 0u);
  EXPECT_EQ(c.totals().voxels_grazed, 40u);
  // A beam crossing the surface, and one down through both particles: each voxel is a row of
  // one, so each is carved.
  const BeamRay across = ray(0.0105f, 0.0005f, 0.f, 0.0105f, 0.0005f, 0.08f, false);
  const BeamRay particles = ray(0.0505f, 0.0005f, 0.f, 0.0505f, 0.0005f, 0.08f, false);
  c.carve(&h, &across, 1, 3);
  c.carve(&h, &particles, 1, 3);
  EXPECT_EQ(c.totals().voxel_updates, 3u);
  EXPECT_EQ(c.totals().voxels_grazed, 40u);
  // Long after the surface was last seen (an object taken away), the same beam carves it.
  ASSERT_EQ(o.graze_recent_frames, 200) << "the default";
  c.carve(&h, &along, 1, 1 + 200);
  EXPECT_EQ(c.totals().voxels_grazed, 80u) << "seen 200 frames ago: still being seen";
  c.carve(&h, &along, 1, 1 + 201);
  EXPECT_EQ(c.totals().voxels_grazed, 80u);
  EXPECT_EQ(c.totals().voxel_updates, 3u + 40u);
  // Off (the turbid-water profile): the beam along the surface carves every voxel it passes.
  o.graze_run = 0;
  VoxelHash h0(4096, 0.001, 0.75, o);
  RayCarver c0(o, 0.001);
  for (int i = 0; i < 40; ++i)
    hit(&h0, 0.0005f + 0.001f * static_cast<float>(i), 0.0005f, 0.0305f, 1);
  c0.carve(&h0, &along, 1, 2);
  EXPECT_EQ(c0.totals().voxel_updates, 40u);
  EXPECT_EQ(c0.totals().voxels_grazed, 0u);
  o.graze_run = kMaxGrazeRun + 1;
  EXPECT_THROW(RayCarver(o, 0.001), std::invalid_argument);
  o.graze_run = 2;
  o.graze_recent_frames = -1;
  EXPECT_THROW(RayCarver(o, 0.001), std::invalid_argument);
}
