// The whole pipeline with simulated frames and poses from the CAN bridge must reconstruct the
// cloud of the direct simulator run (each voxel within 0.1 mm):
// - live: the bridge simulator (BridgeSim::play_fd, what `echosight-bridge-sim --fd` runs)
//   plays the scan in real time into one end of an AF_UNIX SOCK_SEQPACKET socketpair, the
//   daemon's source factory opens `can:fd:N` on the other; frames are timed by the pulses;
// - replay: the same traffic written as a candump log, read with `candump:FILE`.
// Also: the echosight-bridge-sim program over a socketpair reaches CanPoseSource, and the
// config takes the can / candump sources.
#include <gtest/gtest.h>
#include <spawn.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <map>
#include <thread>

#include "firmware_bridge/host/can_pose_source.h"
#include "firmware_bridge/simulator/bridge_sim.h"
#include "pipeline/apps/source_factory.h"
#include "pipeline/config/config.h"
#include "pipeline/graph/pipeline.h"
#include "pipeline/sim/simulation.h"
#include "tests/unit/daemon_run.h"

using namespace echosight;
using namespace echosight::can;

namespace {

using test::compare_clouds;
using test::run_once;
using test::RunOut;

void expect_same_cloud(const RunOut& direct, const RunOut& r, const char* what) {
  const test::CloudDiff diff = compare_clouds(direct, r);
  const std::size_t missing = diff.missing, recounted = diff.recounted;
  const double worst = diff.worst_m, worst_same_count = diff.worst_same_count_m;
  std::printf(
      "[ can %s ] direct %zu voxels, bridge %zu voxels, %zu not in the direct cloud; "
      "voxels with the same points: worst mean diff %.4f mm; %zu voxels gained or lost a "
      "point across a face (worst %.4f mm); frames used %llu/%llu (direct %llu)\n",
      what, direct.voxels.size(), r.voxels.size(), missing, worst_same_count * 1e3, recounted,
      worst * 1e3, static_cast<unsigned long long>(r.totals.used),
      static_cast<unsigned long long>(r.totals.in),
      static_cast<unsigned long long>(direct.totals.used));
  EXPECT_EQ(r.totals.used, direct.totals.used) << r.summary.substr(0, r.summary.find("\"points\""));
  // The bus carries position in 1 um steps: a point that sat within a micrometre of a voxel
  // face can land in the neighbour, which changes those two voxels' point sets (and so their
  // means by up to half a voxel's spread). Every other voxel holds the same points, which must
  // agree within 0.1 mm; the re-binned ones must be rare.
  const double n = static_cast<double>(direct.voxels.size());
  EXPECT_LE(static_cast<double>(missing), 1e-3 * n);
  EXPECT_NEAR(static_cast<double>(r.voxels.size()), n, 1e-3 * n);
  EXPECT_LE(static_cast<double>(recounted), 5e-3 * n);
  EXPECT_LT(worst_same_count, 1e-4)
      << what << " cloud differs from the direct run by more than 0.1 mm";
}

const RunOut& direct_run() {
  static RunOut r = [] {
    Config c = load_config("").config;
    c.sim = test::short_clean_scan();
    return run_once(c, false);
  }();
  return r;
}

}  // namespace

TEST(CanConfig, CanAndCandumpSourcesFromFileAndCommandLine) {
  Config c = load_config("").config;
  EXPECT_TRUE(set_pose_source_url(&c, "candump:/tmp/x.log").empty());
  EXPECT_EQ(c.poses.source, "candump");
  EXPECT_EQ(c.poses.path, "/tmp/x.log");
  EXPECT_TRUE(set_pose_source_url(&c, "can:fd:5").empty());
  EXPECT_EQ(c.poses.source, "can");
  EXPECT_EQ(c.poses.path, "fd:5");
  EXPECT_FALSE(set_pose_source_url(&c, "can:").empty());
  EXPECT_TRUE(set_pose_source_url(&c, "rtde://10.0.0.5").empty());
  EXPECT_EQ(c.poses.source, "rtde");
  const std::string path = testing::TempDir() + "/can_cfg.toml";
  {
    std::FILE* f = std::fopen(path.c_str(), "w");
    std::fputs("[poses]\nsource = \"candump\"\npath = \"scan.log\"\ncan_trigger_wait_s = 0.5\n", f);
    std::fclose(f);
  }
  ConfigResult r = load_config(path);
  ASSERT_TRUE(r.errors.empty()) << r.errors[0];
  EXPECT_EQ(std::filesystem::path(r.config.poses.path).lexically_normal(),
            (std::filesystem::path(testing::TempDir()) / "scan.log")
                .lexically_normal());  // relative to the file
  EXPECT_DOUBLE_EQ(r.config.poses.can_trigger_wait_s, 0.5);
  {
    std::FILE* f = std::fopen(path.c_str(), "w");
    std::fputs("[poses]\nsource = \"can\"\ncan_stall_timeout_s = 0\n", f);
    std::fclose(f);
  }
  r = load_config(path);
  ASSERT_GE(r.errors.size(), 2u);  // no path, and the timeout out of range
}

TEST(CanEndToEnd, BridgeOverSocketpairReconstructsTheDirectRunsCloud) {
  const RunOut& direct = direct_run();
  ASSERT_GT(direct.voxels.size(), 1000u);

  Config cc = load_config("").config;
  cc.sim = test::short_clean_scan();
  int sv[2];
  ASSERT_EQ(::socketpair(AF_UNIX, SOCK_SEQPACKET | SOCK_CLOEXEC, 0, sv), 0);
  BridgeSimOptions o;
  o.sim = Simulation::create(sim_config_for(cc));
  o.drift_ppm = 50;
  BridgeSim bridge(o);
  std::atomic<bool> stop{false};
  std::thread player([&] {
    play_fd(&bridge, sv[0], monotonic_ns() + 50'000'000, &stop);
    ::shutdown(sv[0], SHUT_RDWR);
  });
  ASSERT_TRUE(set_pose_source_url(&cc, "can:fd:" + std::to_string(sv[1])).empty());
  RunOut r;
  try {
    r = run_once(cc, true);  // poses come in real time, so the frames are paced too
  } catch (const std::exception& e) {
    ADD_FAILURE() << e.what();
  }
  stop = true;
  player.join();
  ::close(sv[0]);
  ::close(sv[1]);
  expect_same_cloud(direct, r, "socketpair");
  // Entries mapped on the slew (BridgeLink): 0 on a quiet machine; beside busy loops the first
  // frames are read late and the estimate steps back later, which these absorb.
  const std::size_t slewed = r.summary.find("\"clock_slewed\": ");
  ASSERT_NE(slewed, std::string::npos) << r.summary;
  std::printf("[ can socketpair ] %s\n",
              r.summary.substr(slewed, r.summary.find_first_of(",}", slewed) - slewed).c_str());
  EXPECT_NE(r.summary.find("\"pose_source\": \"can\""), std::string::npos);
  EXPECT_NE(r.summary.find("\"source_counters\""), std::string::npos);
  EXPECT_NE(r.summary.find("\"rejected_bad_crc\": 0"), std::string::npos) << r.summary;
  EXPECT_NE(r.summary.find("\"counter_gaps\": 0"), std::string::npos) << r.summary;
}

TEST(CanEndToEnd, CandumpLogReplayReconstructsTheDirectRunsCloud) {
  const RunOut& direct = direct_run();
  Config cc = load_config("").config;
  cc.sim = test::short_clean_scan();
  BridgeSimOptions o;
  o.sim = Simulation::create(sim_config_for(cc));
  o.drift_ppm = -30;
  BridgeSim bridge(o);
  const std::string path = testing::TempDir() + "/can_e2e.log";
  {
    std::FILE* f = std::fopen(path.c_str(), "w");
    CandumpWriteOptions w;
    w.epoch_ns = 1436509052LL * kNsPerSecond;
    w.jitter_us = 200;
    write_candump(&bridge, f, w);
    std::fclose(f);
  }
  ASSERT_TRUE(set_pose_source_url(&cc, "candump:" + path).empty());
  const RunOut r = run_once(cc, false);
  expect_same_cloud(direct, r, "candump");
  EXPECT_NE(r.summary.find("\"pose_source\": \"candump\""), std::string::npos);
  EXPECT_NE(r.summary.find("\"malformed_lines\": 0"), std::string::npos) << r.summary;
}

TEST(CanEndToEnd, BridgeSimProgramOverASocketpair) {
  int sv[2];
  ASSERT_EQ(::socketpair(AF_UNIX, SOCK_SEQPACKET, 0, sv), 0);
  posix_spawn_file_actions_t fa;
  posix_spawn_file_actions_init(&fa);
  posix_spawn_file_actions_adddup2(&fa, sv[0], 3);
  posix_spawn_file_actions_addclose(&fa, sv[1]);
  const char* argv[] = {
      ECHOSIGHT_BRIDGE_SIM_PATH, "--fd", "3", "--duration", "1", "--pose-rate", "500", nullptr};
  pid_t pid = 0;
  ASSERT_EQ(posix_spawn(&pid, argv[0], &fa, nullptr, const_cast<char**>(argv), environ), 0);
  posix_spawn_file_actions_destroy(&fa);
  ::close(sv[0]);
  CanPoseOptions po;
  po.fd = sv[1];
  {
    CanPoseSource src(po);
    ::close(sv[1]);
    PoseSample p;
    PoseReject why;
    std::uint64_t where;
    int poses = 0, rejected = 0;
    TimeNs first = 0, last = 0;
    const TimeNs deadline = monotonic_ns() + 10 * kNsPerSecond;
    PoseSource::ReadResult res;
    while ((res = src.read(&p, &why, &where)) != PoseSource::ReadResult::kEnd &&
           monotonic_ns() < deadline) {
      if (res == PoseSource::ReadResult::kRejected) ++rejected;
      if (res != PoseSource::ReadResult::kPose) continue;
      if (poses++ == 0) first = p.t_sample_ns;
      last = p.t_sample_ns;
    }
    EXPECT_EQ(res, PoseSource::ReadResult::kEnd);
    EXPECT_EQ(poses, 501);  // 500 Hz for 1 s, both ends
    EXPECT_EQ(rejected, 0);
    // The poses span the bridge's 1 s, mapped onto host time by the clock estimator as they
    // arrive. Its offset is a lower envelope of (receive - bridge) time and only falls as
    // faster frames come, so an early pose read late is mapped late and the span can only
    // shrink: by 1.4 ms once beside a compiler at SCHED_IDLE (docs/testing.md). Never longer;
    // shorter by at most 10 ms (the first frames 10 ms late on a socketpair: a real fault). The
    // estimator's accuracy is held on synthetic delays (CanClock.*, RtdeClockOffset.*).
    const double span = seconds_from_ns(last - first);
    std::printf("[ bridge-sim ] %d poses mapped over %.6f s\n", poses, span);
    EXPECT_LE(span, 1.0 + 1e-4);
    EXPECT_GE(span, 1.0 - 10e-3);
  }
  int status = 0;
  ASSERT_EQ(waitpid(pid, &status, 0), pid);
  EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0);
}
