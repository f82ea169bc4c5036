// The whole pipeline with simulated frames and poses over RTDE from the robot simulator must
// reconstruct the cloud of the direct simulator run: same voxels, each within 0.1 mm. The
// robot simulator's controller clock is the scan clock; the factory puts the frames on the
// host time the clock estimator gives controller time 0 (docs/ur-rtde.md, "Timelines").
// Also: the config accepts frames "sim" + poses "rtde", and summary.json counts the poses.
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <map>
#include <thread>

#include "pipeline/apps/source_factory.h"
#include "pipeline/config/config.h"
#include "pipeline/graph/pipeline.h"
#include "pipeline/sim/rtde_robot_sim.h"
#include "pipeline/sim/simulation.h"
#include "pipeline/sources/rtde/rtde_pose_source.h"
#include "tests/unit/daemon_run.h"

using namespace echosight;

namespace {

using test::compare_clouds;
using test::run_once;
using test::RunOut;

}  // namespace

TEST(RtdeConfig, SimFramesWithRtdePosesAndAddressForms) {
  Config c = load_config("").config;
  EXPECT_TRUE(set_rtde_pose_source(&c, "rtde://10.0.0.5:30004").empty());
  EXPECT_EQ(c.poses.source, "rtde");
  EXPECT_EQ(c.poses.rtde.host, "10.0.0.5");
  EXPECT_FALSE(set_rtde_pose_source(&c, "rtde://host:0").empty());
  const std::string path = testing::TempDir() + "/rtde_cfg.toml";
  {
    std::FILE* f = std::fopen(path.c_str(), "w");
    std::fputs(
        "[frames]\nsource = \"sim\"\n[poses]\nsource = \"rtde\"\npath = \"rtde://ur.local:31000\"\n"
        "rtde_frequency_hz = 125\n",
        f);
    std::fclose(f);
  }
  ConfigResult r = load_config(path);
  ASSERT_TRUE(r.errors.empty()) << r.errors[0];
  EXPECT_EQ(r.config.poses.rtde.host, "ur.local");
  EXPECT_EQ(r.config.poses.rtde.port, 31000);
  {
    std::FILE* f = std::fopen(path.c_str(), "w");
    std::fputs("[poses]\nsource = \"rtde\"\npath = \"ur.local:70000\"\n", f);
    std::fclose(f);
  }
  r = load_config(path);
  ASSERT_FALSE(r.errors.empty());
  EXPECT_NE(r.errors[0].find("poses.path"), std::string::npos) << r.errors[0];
}

TEST(RtdeEndToEnd, PosesOverRtdeReconstructTheDirectRunsCloud) {
  Config direct_cfg = load_config("").config;
  direct_cfg.sim = test::short_clean_scan();
  const RunOut direct = run_once(direct_cfg, false);
  ASSERT_GT(direct.voxels.size(), 1000u);

  RtdeRobotSimOptions o;
  o.sim = Simulation::create(sim_config_for(direct_cfg));
  RtdeRobotSim robot(o);
  robot.start();
  Config rc = direct_cfg;
  ASSERT_TRUE(
      set_rtde_pose_source(&rc, "rtde://127.0.0.1:" + std::to_string(robot.port())).empty());
  // Poses arrive in real time, so the frames must be paced too.
  const RunOut r = run_once(rc, true);

  EXPECT_EQ(r.totals.used, direct.totals.used) << r.summary.substr(0, r.summary.find("\"points\""));
  // Same voxels, by key.
  const test::CloudDiff diff = compare_clouds(direct, r);
  const std::size_t missing = diff.missing;
  const double worst = diff.worst_m;
  std::printf(
      "[ rtde ] direct %zu voxels, rtde %zu voxels, %zu not in the direct cloud, worst mean diff "
      "%.3g mm; "
      "frames used %llu/%llu; the robot sent %llu of %llu packages late (worst %.1f ms), "
      "skipped %llu ticks\n",
      direct.voxels.size(), r.voxels.size(), missing, worst * 1e3,
      static_cast<unsigned long long>(r.totals.used), static_cast<unsigned long long>(r.totals.in),
      static_cast<unsigned long long>(robot.packages_late()),
      static_cast<unsigned long long>(robot.packages_sent()), robot.worst_late_s() * 1e3,
      static_cast<unsigned long long>(robot.ticks_skipped()));
  EXPECT_EQ(r.voxels.size(), direct.voxels.size());
  EXPECT_EQ(missing, 0u);
  EXPECT_LT(worst, 1e-4) << "RTDE cloud differs from the direct run by more than 0.1 mm";
  EXPECT_NE(r.summary.find("\"pose_source\": \"rtde\""), std::string::npos);
  EXPECT_NE(r.summary.find("\"malformed\": 0"), std::string::npos) << r.summary;
  // The RTDE source's own counters are in the summary too.
  EXPECT_NE(r.summary.find("\"source_counters\""), std::string::npos);
  EXPECT_NE(r.summary.find("\"connects\": 1"), std::string::npos) << r.summary;
  EXPECT_NE(r.summary.find("\"skipped_packages\": 0"), std::string::npos) << r.summary;
}
