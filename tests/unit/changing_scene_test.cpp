// Issue #22 item 5, a changing scene: an object taken away between passes disappears from the
// evidence map once its place is scanned again, and what was under it appears. A sweep of a
// flat bed with a 20 x 20 x 20 mm box on it, beams straight down from 100 mm, the slice moving
// 1 mm a frame (the simulator's 30 mm/s at 30 frames/s); the map's own insert and carve, as the
// voxel hash stage runs them. Deterministic: the number of passes is a property of the model
// (docs/config.md "[voxel.occupancy]").
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <vector>

#include "pipeline/voxel/ray_carver.h"
#include "pipeline/voxel/voxel_hash.h"

using namespace echosight;

namespace changing_scene_test {

constexpr float kBoxLo = 0.010f, kBoxHi = 0.030f, kBoxTop = 0.020f;

struct Sweep {
  VoxelHash map;
  RayCarver carver;
  std::uint32_t frame = 0;
  explicit Sweep(const OccupancyParams& o) : map(1 << 16, 0.001, 0.75, o), carver(o, 0.001) {}

  // One pass over y in [0, 40] mm; x beams every 0.25 mm.
  void pass(bool box) {
    std::vector<PointXYZI> pts;
    std::vector<BeamRay> rays;
    for (float y = 0.0003f; y < 0.040f; y += 0.001f, ++frame) {
      pts.clear();
      rays.clear();
      for (float x = 0.0001f; x < 0.040f; x += 0.00025f) {
        const bool on_box = box && x > kBoxLo && x < kBoxHi && y > kBoxLo && y < kBoxHi;
        const float z = on_box ? kBoxTop : 0.0003f;
        pts.push_back({x, y, z, 150.f});
        BeamRay r;
        r.start[0] = x, r.start[1] = y, r.start[2] = 0.1f;
        r.end[0] = x, r.end[1] = y, r.end[2] = z;
        r.hit = 1;
        rays.push_back(r);
      }
      map.insert_batch(pts.data(), static_cast<std::uint32_t>(pts.size()), frame);
      carver.carve(&map, rays.data(), static_cast<std::uint32_t>(rays.size()), frame);
    }
  }
  // Output voxels above the bed (the box's top) and on the bed under the box.
  void count(std::size_t* box_top, std::size_t* bed_under) const {
    *box_top = *bed_under = 0;
    for (std::size_t i = 0; i < map.size(); ++i) {
      const Voxel& v = map.stored(i);
      if (!map.is_output(v)) continue;
      const bool under = v.mean[0] > kBoxLo + 0.001f && v.mean[0] < kBoxHi - 0.001f &&
                         v.mean[1] > kBoxLo + 0.001f && v.mean[1] < kBoxHi - 0.001f;
      if (v.mean[2] > 0.010f) ++*box_top;
      if (v.mean[2] < 0.001f && under) ++*bed_under;
    }
  }
};

// Passes after the box is gone until none of its top is output (0: never, within `limit`).
int passes_to_forget(const OccupancyParams& o, int passes_with_box, int limit,
                     std::size_t* top_before, std::size_t* bed_after) {
  Sweep s(o);
  for (int p = 0; p < passes_with_box; ++p) s.pass(true);
  std::size_t top, bed;
  s.count(&top, &bed);
  *top_before = top;
  EXPECT_EQ(bed, 0u) << "the box hides the bed under it";
  for (int p = 1; p <= limit; ++p) {
    s.pass(false);
    s.count(&top, &bed);
    if (top == 0) {
      *bed_after = bed;
      return p;
    }
  }
  return 0;
}

OccupancyParams defaults() { return OccupancyParams{}; }

}  // namespace changing_scene_test

using namespace changing_scene_test;

TEST(ChangingScene, ABoxTakenAwayFadesOnceItsPlaceIsScannedAgain) {
  std::size_t top = 0, bed = 0;
  // Seen once: the top is in the map from one pass.
  const int after_one = passes_to_forget(defaults(), 1, 20, &top, &bed);
  std::printf("box seen in 1 pass: %zu top voxels, gone after %d passes without it\n", top,
              after_one);
  EXPECT_GT(top, 300u);
  EXPECT_GE(after_one, 1);
  // Seen for long (its evidence at clamp_max): it takes longer, and still goes.
  const int after_ten = passes_to_forget(defaults(), 10, 30, &top, &bed);
  std::printf(
      "box seen in 10 passes: %zu top voxels, gone after %d passes without it; %zu bed "
      "voxels under it then\n",
      top, after_ten, bed);
  EXPECT_GT(after_ten, after_one) << "more evidence takes more passes to undo";
  EXPECT_LE(after_ten, 10) << "clamp_max 3.5 / miss 0.4: at most 9 frames of misses";
  EXPECT_GT(bed, 300u) << "the bed under the box appears";
  // The same model in numbers: a voxel seen in every pass sits at clamp_max and falls below the
  // threshold after ceil((3.5 - 0) / 0.4) = 9 frames with a beam through its points; one pass
  // gives each voxel one such frame at this sweep (1 mm a frame, 0.5 mm carve radius).
  EXPECT_EQ(after_ten, 9);
}

TEST(ChangingScene, TheTurbidWaterProfileForgetsFaster) {
  OccupancyParams o = defaults();
  o.threshold = 0.5f;
  o.carve_radius_m = 0.001;  // systemd/examples/turbid-water.toml
  std::size_t top = 0, bed = 0;
  const int after_ten = passes_to_forget(o, 10, 30, &top, &bed);
  std::printf("turbid-water profile, box seen in 10 passes: gone after %d passes\n", after_ten);
  // ceil((3.5 - 0.5) / 0.4) = 8 frames of misses, still one per pass here: the planes of the
  // frames either side lie 1.0 mm from the voxel's points, just outside the 1 mm radius.
  EXPECT_EQ(after_ten, 8);
}
