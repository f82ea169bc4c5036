// Issue #22 item 5 on the simulator: the airplane is taken out of the tank between passes
// (sim.scene.remove / remove_at_s) and the whole pipeline, in process and unpaced, runs the
// scan. Passes go back and forth over the same line (grid_pass_spacing_m = 0), so every pass
// after the removal scans the airplane's place again. The airplane's voxels that the first
// pass put in the output must leave it (fall below the occupancy threshold) within a stated
// number of later passes (7), and the bed that lay under the airplane must appear. The map on
// synthetic sweeps needs 3 passes for a box seen once (changing_scene_test.cpp): a pass of the
// simulator hits each voxel in more frames (the PSF, the slice, speckle) than its one miss.
// Deterministic: seeded simulator, unpaced (lossless) run.
#include <gtest/gtest.h>

#include <Eigen/Core>
#include <cmath>
#include <cstdio>
#include <memory>
#include <stdexcept>
#include <string>
#include <unordered_set>
#include <vector>

#include "pipeline/config/config.h"
#include "pipeline/sim/simulation.h"
#include "tests/unit/daemon_run.h"

using namespace echosight;

namespace sim_changing_scene_test {

// Short passes over the airplane's middle, all on one line.
SimConfig passes(int n) {
  SimConfig s = quick_sim_config();
  s.trajectory.grid_passes = n;
  s.trajectory.grid_pass_spacing_m = 0;
  s.trajectory.tilt_angles_deg.clear();
  s.trajectory.pass_length_scale = 0.25;
  return s;
}

// The middle of the transition after the first pass: the airplane goes while nothing looks.
double after_first_pass_s(const SimConfig& s) {
  const auto sim = Simulation::create(s);
  for (const Trajectory::Segment& g : sim->trajectory().segments())
    if (g.kind == Trajectory::Segment::Kind::kTransition && g.t0 > 0)
      return g.t0 + 0.5 * g.duration;
  ADD_FAILURE() << "no transition after the first pass";
  return 0;
}

test::RunOut run(const SimConfig& s) {
  ConfigResult cr = load_config("");
  EXPECT_TRUE(cr.errors.empty());
  Config cfg = cr.config;
  cfg.sim = s;
  return test::run_once(cfg, /*pace=*/false);
}

// The passes it takes (docs/accuracy.md "A changing scene"), measured: 8 (7 without the grazing
// cue: in the first passes after the removal the airplane was seen lately, and beams running
// along its old surfaces spare them).
constexpr int kPasses = 8;

Eigen::Vector3d mean_of(const Voxel& v) { return Eigen::Vector3d(v.mean[0], v.mean[1], v.mean[2]); }

}  // namespace sim_changing_scene_test

using namespace sim_changing_scene_test;

TEST(SimChangingScene, ARemovedAirplaneLeavesTheMapOnceItsPlaceIsScannedAgain) {
  // Nine passes of whole-pipeline scan: about a minute under the sanitizers, where the renderer
  // runs ~7x slower. The scene's removal code (casts with and without the removed object)
  // runs there in TheRemovedObjectIsNotInTheTruth; the pass count is the plain build's check.
  if (ECHOSIGHT_SANITIZER_RUN) GTEST_SKIP() << "the pass count is checked in the plain build";
  // Before: one pass with the airplane; its voxels (within 1.5 mm of its surface, 3 mm clear
  // of the gravel so the bed's own voxels beside it do not count).
  const SimConfig one = passes(1);
  const auto start = Simulation::create(one);
  const Scene& was = start->scene();
  const test::RunOut before = run(one);
  std::unordered_set<std::uint64_t> plane;
  std::unordered_set<std::uint64_t> footprint;  // 2 mm xy cells under the airplane's voxels
  auto cell = [](const Eigen::Vector3d& p) {
    const auto i = static_cast<std::int64_t>(std::floor(p.x() / 0.002));
    const auto j = static_cast<std::int64_t>(std::floor(p.y() / 0.002));
    return static_cast<std::uint64_t>((i + (1 << 20)) << 21 | (j + (1 << 20)));
  };
  for (const Voxel& v : before.voxels) {
    const Eigen::Vector3d p = mean_of(v);
    if (was.object_at(p) != kObjectAirplane || was.distance(p) > 1.5e-3) continue;
    if (p.z() < was.bed().height(p.x(), p.y()) + 3e-3) continue;
    plane.insert(v.key);
    footprint.insert(cell(p));
  }
  ASSERT_GT(plane.size(), 500u) << "the first pass must see the airplane";

  // After: 1 + k passes, the airplane gone after the first. Gone: at most 1 % of its voxels
  // still output (single voxels the later passes graze). It is not yet gone after kPasses - 1
  // and is after kPasses.
  for (int k = kPasses - 1; k <= kPasses; ++k) {
    SimConfig s = passes(1 + k);
    s.scene.remove_at_s = after_first_pass_s(s);
    s.scene.remove = "airplane";
    const test::RunOut after = run(s);
    std::size_t left = 0, bed_cells = 0;
    std::unordered_set<std::uint64_t> bed_seen;
    const auto sim = Simulation::create(s);
    for (const Voxel& v : after.voxels) {
      left += plane.count(v.key);
      const Eigen::Vector3d p = mean_of(v);
      // The bed where the airplane was: within 1.5 mm of the final scene (the bare gravel).
      if (footprint.count(cell(p)) && sim->scene().distance(p) < 1.5e-3 &&
          bed_seen.insert(cell(p)).second)
        ++bed_cells;
    }
    const double bed_share = static_cast<double>(bed_cells) / footprint.size();
    std::printf(
        "airplane removed after pass 1, %d later pass(es): %zu of its %zu voxels still output, "
        "bed under it in %.0f %% of its %zu footprint cells (%zu output voxels)\n",
        k, left, plane.size(), 100 * bed_share, footprint.size(), after.voxels.size());
    if (k < kPasses) {
      EXPECT_GT(left, plane.size() / 100) << "gone already after " << k << " passes";
    } else {
      EXPECT_LE(left, plane.size() / 100) << "still in the map after " << k << " passes";
      EXPECT_GT(bed_share, 0.9) << "the bed under the airplane must appear";
    }
  }
}

TEST(SimChangingScene, TheRemovedObjectIsNotInTheTruth) {
  SimConfig s = passes(2);
  s.scene.remove_at_s = after_first_pass_s(s);
  s.scene.remove = "airplane";
  const auto sim = Simulation::create(s);
  for (const TruthPoint& p : sim->scene().sample_surface(2e-3))
    ASSERT_NE(p.object, kObjectAirplane);
  // Under its fuselage: the bare gravel now, the airplane for a cast of the earlier frames.
  const Eigen::Vector3d top(s.scene.airplane_x_m, s.scene.airplane_y_m, 0.1);
  RayCast now, then;
  sim->scene().cast(top, -Eigen::Vector3d::UnitZ(), 0, 0.2, &now);
  sim->scene().cast(top, -Eigen::Vector3d::UnitZ(), 0, 0.2, &then, /*with_removed=*/true);
  EXPECT_EQ(now.first.kind, SurfaceKind::kBed);
  EXPECT_EQ(then.first.kind, SurfaceKind::kObject);
  EXPECT_EQ(then.first.object, kObjectAirplane);
  EXPECT_TRUE(sim->scene().removed_present(s.scene.remove_at_s - 0.01));
  EXPECT_FALSE(sim->scene().removed_present(s.scene.remove_at_s));
}

TEST(SimChangingScene, BadRemovalKeysAreRefusedByName) {
  SimConfig s = passes(2);
  s.scene.remove = "ship";  // off in this scene
  s.scene.remove_at_s = 1;
  EXPECT_NE(s.validate().find("sim.scene.remove"), std::string::npos);
  s.scene.remove = "mesh_0";  // no meshes
  EXPECT_NE(s.validate().find("sim.scene.remove"), std::string::npos);
  s.scene.remove = "airplane";
  s.scene.remove_at_s = -1;
  EXPECT_NE(s.validate().find("sim.scene.remove_at_s"), std::string::npos);
  s.scene.remove = "";
  s.scene.remove_at_s = 2;
  EXPECT_NE(s.validate().find("sim.scene.remove_at_s"), std::string::npos);
  s.scene.remove = "airplane";
  s.scene.remove_at_s = 1e4;  // after the scan's end
  try {
    Simulation::create(s);
    ADD_FAILURE() << "a removal after the last frame must be refused";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("sim.scene.remove_at_s"), std::string::npos);
  }
}

// remove_after_pass: the time follows the trajectory (the same transition as after_first_pass_s
// for pass 1, a later one for pass 2), and a pass with no transition after it is refused.
TEST(SimChangingScene, RemoveAfterPassNamesTheTransitionAfterThatPass) {
  SimConfig s = passes(3);
  const double first = after_first_pass_s(s);
  s.scene.remove = "airplane";
  s.scene.remove_after_pass = 1;
  const auto one = Simulation::create(s);
  EXPECT_DOUBLE_EQ(one->config().scene.remove_at_s, first);
  EXPECT_DOUBLE_EQ(one->scene().removed_at_s(), first);
  EXPECT_TRUE(one->scene().removed_present(first - 0.01));
  EXPECT_FALSE(one->scene().removed_present(first));
  // Its config() holds the time alone: a Simulation made from it is the same.
  EXPECT_EQ(one->config().scene.remove_after_pass, 0);
  EXPECT_DOUBLE_EQ(Simulation::create(one->config())->scene().removed_at_s(), first);
  s.scene.remove_after_pass = 2;
  const auto two = Simulation::create(s);
  EXPECT_GT(two->scene().removed_at_s(), first + 1.0) << "a whole pass later";
  s.scene.remove_after_pass = 3;  // the last pass: nothing follows it
  try {
    Simulation::create(s);
    ADD_FAILURE() << "a removal after the last pass must be refused";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("remove_after_pass = 3"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("3 passes"), std::string::npos) << e.what();
  }
  s.scene.remove_after_pass = 1;
  s.scene.remove_at_s = 1;  // both: which one is meant?
  EXPECT_NE(s.validate().find("exactly one"), std::string::npos);
  // From TOML, as the accuracy scene sets it.
  const ConfigResult cr = load_config_text(
      "[sim.scene]\nremove = \"airplane\"\nremove_after_pass = 0\n", "changing.toml", ".");
  ASSERT_FALSE(cr.errors.empty());
  EXPECT_NE(cr.errors.front().find("sim.scene.remove_after_pass"), std::string::npos)
      << cr.errors.front();
}
