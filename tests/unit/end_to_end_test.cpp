// End to end: simulated scan -> echosight pipeline (all stages on their threads) -> voxel map,
// checked against the simulator's ground truth.
#include <gtest/gtest.h>

#include <Eigen/Core>
#include <algorithm>
#include <cstring>
#include <memory>
#include <unordered_map>
#include <vector>

#include "pipeline/apps/source_factory.h"
#include "pipeline/config/config.h"
#include "pipeline/graph/pipeline.h"
#include "pipeline/sim/simulation.h"
#include "pipeline/sim/truth.h"
#include "pipeline/voxel/voxel_hash.h"

using namespace echosight;

namespace {

struct RunResult {
  std::vector<Voxel> voxels;
  std::shared_ptr<const Simulation> sim;
  Pipeline::FrameTotals totals;
  int beams = 0;
};

SimConfig test_sim(bool noise) {
  SimConfig s = quick_sim_config();
  s.noise = noise;
  return s;
}

RunResult run(const SimConfig& sim) {
  ConfigResult cr = load_config("");
  EXPECT_TRUE(cr.errors.empty());
  Config cfg = cr.config;
  cfg.sim = sim;
  Sources src = make_sources(cfg);
  RunResult r;
  r.sim = src.simulation;
  r.beams = cfg.echo.beams;
  Pipeline p(cfg, std::move(src.frames), std::move(src.poses), /*pace=*/false, /*realtime=*/false);
  p.start();
  p.join();
  r.totals = p.frame_totals();
  r.voxels.resize(p.hash().size());
  p.hash().copy_to(r.voxels.data());
  return r;
}

// Brute-force nearest distance from each truth point to the cloud, on a coarse grid index.
double coverage(const std::vector<TruthPoint>& truth, const std::vector<Voxel>& cloud, double tau) {
  const double cell = tau;
  std::unordered_map<std::uint64_t, std::vector<Eigen::Vector3f>> grid;
  auto key = [cell](double x, double y, double z) {
    std::uint64_t k = 0;
    VoxelHash::pack_key(static_cast<std::int64_t>(std::floor(x / cell)),
                        static_cast<std::int64_t>(std::floor(y / cell)),
                        static_cast<std::int64_t>(std::floor(z / cell)), &k);
    return k;
  };
  for (const Voxel& v : cloud)
    grid[key(v.mean[0], v.mean[1], v.mean[2])].push_back({v.mean[0], v.mean[1], v.mean[2]});
  std::size_t covered = 0;
  for (const TruthPoint& t : truth) {
    bool hit = false;
    for (int dx = -1; dx <= 1 && !hit; ++dx)
      for (int dy = -1; dy <= 1 && !hit; ++dy)
        for (int dz = -1; dz <= 1 && !hit; ++dz) {
          auto it = grid.find(key(t.position.x() + dx * cell, t.position.y() + dy * cell,
                                  t.position.z() + dz * cell));
          if (it == grid.end()) continue;
          for (const auto& p : it->second)
            if ((p.cast<double>() - t.position).norm() <= tau) {
              hit = true;
              break;
            }
        }
    covered += hit;
  }
  return truth.empty() ? 0.0 : static_cast<double>(covered) / truth.size();
}

}  // namespace

TEST(EndToEnd, NoiseFreeScanLiesOnTheTrueSurface) {
  if (ECHOSIGHT_SANITIZER_RUN)
    GTEST_SKIP() << "a figure of the full scan, held in the plain build; the sanitizers run the "
                    "same stages through PipelineThreads and DaemonCli";
  const RunResult r = run(test_sim(false));
  ASSERT_GT(r.voxels.size(), 10000u);
  EXPECT_EQ(r.totals.in, r.totals.used + r.totals.dropped);
  std::size_t within = 0;
  for (const Voxel& v : r.voxels)
    within += r.sim->scene().distance(Eigen::Vector3d(v.mean[0], v.mean[1], v.mean[2])) <= 1e-3;
  const double frac = static_cast<double>(within) / r.voxels.size();
  std::printf("noise off: %zu voxels, %.4f within 1 mm of the true surface\n", r.voxels.size(),
              frac);
  // README.md's figure: 0.9967 measured (2026-12-23), deterministic by seed.
  EXPECT_GE(frac, 0.995);
}

TEST(EndToEnd, DefaultNoiseMeetsAccuracyAndCoverage) {
  if (ECHOSIGHT_SANITIZER_RUN)
    GTEST_SKIP() << "a figure of the full scan, held in the plain build; the sanitizers run the "
                    "same stages through PipelineThreads and DaemonCli";
  const RunResult r = run(test_sim(true));
  ASSERT_GT(r.voxels.size(), 10000u);
  double sum = 0;
  for (const Voxel& v : r.voxels)
    sum += r.sim->scene().distance(Eigen::Vector3d(v.mean[0], v.mean[1], v.mean[2]));
  const double mean_mm = 1e3 * sum / r.voxels.size();
  const std::vector<TruthPoint> visible = visible_surface(*r.sim, r.beams, 1e-3);
  ASSERT_GT(visible.size(), 1000u);
  const double cov = coverage(visible, r.voxels, 2e-3);
  std::printf(
      "noise on: %zu voxels, mean distance %.4f mm, coverage of the visible surface at 2 mm %.4f\n",
      r.voxels.size(), mean_mm, cov);
  // Measured 0.180 mm and 0.9785 with the evidence map (2026-12-24; 0.160 mm and 0.979 with
  // every voxel output, 2026-12-23), deterministic by seed. The bounds sit just beyond them.
  EXPECT_LE(mean_mm, 0.19);
  EXPECT_GE(cov, 0.97);
}

TEST(EndToEnd, DeterministicBySeed) {
  // Determinism is a property of the build that ships; under the sanitizers (three runs of the
  // simulator at about 8x the cost) every stage runs in PipelineThreads and DaemonCli.
  if (ECHOSIGHT_SANITIZER_RUN) GTEST_SKIP() << "checked in the plain build";
  // One grid pass of a third of the length: every noise source and stage runs, at a third of
  // the cost (three runs).
  SimConfig same = test_sim(true);
  same.trajectory.pass_length_scale = 0.35;
  same.trajectory.grid_passes = 1;
  const RunResult a = run(same);
  const RunResult b = run(same);
  ASSERT_GT(a.voxels.size(), 1000u);
  ASSERT_EQ(a.voxels.size(), b.voxels.size());
  EXPECT_EQ(std::memcmp(a.voxels.data(), b.voxels.data(), a.voxels.size() * sizeof(Voxel)), 0)
      << "the same seed must give the identical cloud";
  SimConfig other = same;
  other.seed = 99;
  const RunResult c = run(other);
  EXPECT_TRUE(c.voxels.size() != a.voxels.size() ||
              std::memcmp(a.voxels.data(), c.voxels.data(), a.voxels.size() * sizeof(Voxel)) != 0);
}

// Small enough for ThreadSanitizer: every stage thread runs, drains and finishes; every frame
// is accounted for.
TEST(PipelineThreads, TinyScanDrainsAndAccountsEveryFrame) {
  SimConfig s = quick_sim_config();
  s.trajectory.pass_length_scale = 0.15;
  s.trajectory.tilt_angles_deg.clear();
  s.trajectory.grid_passes = 1;
  const RunResult r = run(s);
  EXPECT_GT(r.totals.used, 20u);
  EXPECT_EQ(r.totals.in, r.totals.used + r.totals.dropped);
  EXPECT_GT(r.voxels.size(), 500u);
}
