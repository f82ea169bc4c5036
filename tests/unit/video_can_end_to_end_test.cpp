// The deployed capture path: the simulated scanner's video reaches the daemon through a named
// pipe that OpenCV reads (echosight-sim-video writing YUV4MPEG2), the probe poses and the
// frame-sync pulses through the CAN bridge (echosight-bridge-sim over a socketpair), both
// programs started on one scan clock. Frames carry no counter: each takes the pulse it
// arrived after (PulseMatchedFrameSource). The cloud must be the direct simulator run's, and
// the capture faults (a stall, frames sent twice, a frame torn off by a dropped link) must
// each show in the counters, with no frame unaccounted for.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <spawn.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <string>
#include <vector>

#include "pipeline/config/config.h"
#include "tests/unit/daemon_run.h"
#include "tests/unit/plus_test_data.h"  // slurp

using namespace echosight;

namespace {

const test::RunOut& direct_run_for_video() {
  static test::RunOut r = [] {
    Config c = load_config("").config;
    c.sim = test::short_clean_scan();
    c.sim.render.elevation_rays = 1;  // as the rig's config: see write_rig_config
    return test::run_once(c, false);
  }();
  return r;
}

// The scan of test::short_clean_scan() as a config file both simulators read, drawn with one
// ray across the slice (a third of the rays): the simulated scanner must render in real time
// beside the daemon and the bridge on two cores whose speed, on a shared host, has been seen
// to vary 3-4x (docs/testing.md); what is tested is the capture path, not the image model.
std::string write_rig_config(const std::string& dir, const std::string& fifo) {
  const std::string path = dir + "/video_rig.toml";
  std::FILE* f = std::fopen(path.c_str(), "w");
  std::fprintf(f,
               "[frames]\nsource = \"video\"\npath = \"%s\"\n"
               "[poses]\nsource = \"can\"\npath = \"fd:3\"\ncan_capture_latency_s = 0.005\n"
               "[sim]\npreset = \"quick\"\nnoise = false\n"
               "[sim.trajectory]\npass_length_scale = 0.4\ntilt_angles_deg = []\n"
               "[sim.render]\nelevation_rays = 1\n",
               fifo.c_str());
  std::fclose(f);
  return path;
}

pid_t spawn_rig_process(std::vector<std::string> args, int fd_as_3,
                        const std::string& stderr_path = "") {
  posix_spawn_file_actions_t fa;
  posix_spawn_file_actions_init(&fa);
  if (fd_as_3 >= 0) posix_spawn_file_actions_adddup2(&fa, fd_as_3, 3);
  if (!stderr_path.empty())
    posix_spawn_file_actions_addopen(&fa, 2, stderr_path.c_str(), O_WRONLY | O_CREAT | O_TRUNC,
                                     0644);
  std::vector<char*> argv;
  for (auto& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);
  pid_t pid = 0;
  const int rc = posix_spawn(&pid, argv[0], &fa, nullptr, argv.data(), environ);
  posix_spawn_file_actions_destroy(&fa);
  return rc == 0 ? pid : -1;
}

int wait_rig_process(pid_t pid) {
  int st = 0;
  if (waitpid(pid, &st, 0) != pid) return -1;
  return WIFEXITED(st) ? WEXITSTATUS(st) : 128 + WTERMSIG(st);
}

std::uint64_t summary_counter(const std::string& summary, const std::string& key) {
  const std::string k = "\"" + key + "\": ";
  const std::size_t at = summary.find(k);
  return at == std::string::npos ? ~0ULL : std::stoull(summary.substr(at + k.size()));
}

// A count from echosight-sim-video's closing line ("..., 10 doubled (0 second copies skipped
// late), 0 torn, 3 late, ..."): the number before `what`, or ~0 if the line is not there.
std::uint64_t sim_video_count(const std::string& log, const std::string& what) {
  const std::size_t at = log.find(" " + what);
  if (at == std::string::npos) return ~0ULL;
  const std::size_t start = log.find_last_of(" (", at - 1);
  return std::stoull(log.substr(start + 1, at - start - 1));
}

struct VideoRun {
  test::RunOut out;
  int bridge_rc = -1, video_rc = -1;
  // Frames the simulated scanner itself never sent because it rendered them too late to leave
  // on time: on a loaded machine it drops them as a capture device would, and each leaves its
  // pulse without a frame. Counted, so the checks below can add them instead of an allowance
  // for the machine's speed. (Its "dropped with the pipe full" are not added: 4 of them come
  // with the torn frame's outage on a quiet machine too, inside the allowance below.)
  std::uint64_t writer_lost = 0;
  // A doubled frame's second copies it sent, and those it skipped because they would have left
  // late (landing on the next pulse instead of between two).
  std::uint64_t doubled = 0, copies_late = 0;
  std::string video_log;
};

VideoRun run_video_rig(const std::string& name, const std::vector<std::string>& faults) {
  const std::string dir = testing::TempDir() + "/" + name;
  std::filesystem::create_directories(dir);
  const std::string fifo = dir + "/video.y4m";
  std::filesystem::remove(fifo);
  EXPECT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
  const std::string cfg_path = write_rig_config(dir, fifo);
  int sv[2];
  EXPECT_EQ(::socketpair(AF_UNIX, SOCK_SEQPACKET | SOCK_CLOEXEC, 0, sv), 0);
  // Both simulators start the scan 1 s from now (the video simulator renders ahead from its
  // start-up on). The daemon opens the capture once the bridge's clock has 16 time-sync
  // samples; frames written before that are lost, as a capture device's are.
  const std::string start = std::to_string(monotonic_ns() + 1'000'000'000LL);
  VideoRun v;
  const pid_t bridge = spawn_rig_process(
      {ECHOSIGHT_BRIDGE_SIM_PATH, "--config", cfg_path, "--fd", "3", "--start-ns", start}, sv[0]);
  std::vector<std::string> vargs = {
      ECHOSIGHT_SIM_VIDEO_PATH, "--config", cfg_path, "--out", fifo, "--start-ns", start,
      "--latency-ms",           "5"};
  for (const std::string& f : faults) vargs.insert(vargs.end(), {"--fault", f});
  const std::string video_log = dir + "/sim_video.log";
  const pid_t video = spawn_rig_process(vargs, -1, video_log);
  ::close(sv[0]);
  EXPECT_GT(bridge, 0);
  EXPECT_GT(video, 0);
  ConfigResult cr = load_config(cfg_path);
  EXPECT_TRUE(cr.errors.empty()) << (cr.errors.empty() ? "" : cr.errors[0]);
  EXPECT_TRUE(set_pose_source_url(&cr.config, "can:fd:" + std::to_string(sv[1])).empty());
  try {
    v.out = test::run_once(cr.config, true);
  } catch (const std::exception& e) {
    ADD_FAILURE() << e.what();
    ::kill(video, SIGTERM);
    ::kill(bridge, SIGTERM);
  }
  ::close(sv[1]);
  v.video_rc = wait_rig_process(video);
  v.bridge_rc = wait_rig_process(bridge);
  v.video_log = test::slurp(video_log);
  const std::uint64_t late = sim_video_count(v.video_log, "late,");
  EXPECT_NE(late, ~0ULL) << "no closing line from echosight-sim-video: " << v.video_log;
  if (late != ~0ULL) v.writer_lost = late;
  v.doubled = sim_video_count(v.video_log, "doubled");
  v.copies_late = sim_video_count(v.video_log, "second copies");
  EXPECT_NE(v.doubled, ~0ULL) << v.video_log;
  EXPECT_NE(v.copies_late, ~0ULL) << v.video_log;
  std::printf("[ video+can ] %s", v.video_log.c_str());
  return v;
}

}  // namespace

TEST(VideoCanEndToEnd, PipeAndBridgeReconstructTheDirectRunsCloud) {
  const test::RunOut& direct = direct_run_for_video();
  ASSERT_GT(direct.voxels.size(), 1000u);
  const VideoRun v = run_video_rig("video_clean", {});
  EXPECT_EQ(v.video_rc, 0);
  EXPECT_EQ(v.bridge_rc, 0);
  const std::string& s = v.out.summary;
  const test::CloudDiff d = test::compare_clouds(direct, v.out);
  const double n = static_cast<double>(direct.voxels.size());
  std::printf(
      "[ video+can ] direct %zu voxels, %llu frames used; pipe %zu voxels, %llu frames used of "
      "%llu; %zu not in the direct cloud, %zu recounted, worst same-count diff %.4f mm; "
      "matched %llu, repeated %llu, no pulse near %llu, pulses without frame %llu\n",
      direct.voxels.size(), static_cast<unsigned long long>(direct.totals.used),
      v.out.voxels.size(), static_cast<unsigned long long>(v.out.totals.used),
      static_cast<unsigned long long>(v.out.totals.in), d.missing, d.recounted,
      d.worst_same_count_m * 1e3, static_cast<unsigned long long>(summary_counter(s, "matched")),
      static_cast<unsigned long long>(summary_counter(s, "repeated_frame_sync")),
      static_cast<unsigned long long>(summary_counter(s, "no_pulse_near")),
      static_cast<unsigned long long>(summary_counter(s, "pulses_without_frame")));
  EXPECT_NE(s.find("\"frame_source\": \"video_stream\""), std::string::npos) << s.substr(0, 400);
  // A live capture loses the frames written before the daemon reads (its start-up: the
  // bridge's clock settles first, and the backlog of the first open is dropped as stale).
  // After that every frame takes its own pulse, or - held up on the way by a loaded machine -
  // is refused, which leaves its pulse without a frame; none is stamped with a guess.
  // (The writer also skips frames it renders too late on a loaded machine, as a capture
  // device drops them: the floor is only that most of the scan got through.)
  EXPECT_GE(v.out.totals.used, direct.totals.used / 2);
  EXPECT_EQ(summary_counter(s, "matched"), v.out.totals.used);
  EXPECT_EQ(summary_counter(s, "repeated_frame_sync"), 0u);
  EXPECT_LE(summary_counter(s, "no_pulse_near"), direct.totals.used / 10);
  EXPECT_LE(summary_counter(s, "pulses_without_frame"),
            summary_counter(s, "no_pulse_near") + summary_counter(s, "stream_stale_frames") +
                v.writer_lost);
  EXPECT_EQ(v.out.totals.in, v.out.totals.used + v.out.totals.dropped);
  // Each frame got its pulse's time, which is the simulator's frame time: the points are the
  // direct run's. Voxels seen only by the lost first frames hold fewer points.
  EXPECT_LE(static_cast<double>(d.missing), 1e-3 * n);
  EXPECT_LE(static_cast<double>(d.recounted), 0.05 * n);
  EXPECT_LT(d.worst_same_count_m, 1e-5);
}

TEST(VideoCanEndToEnd, CaptureFaultsAreCountedAndTheCloudStaysClean) {
  const test::RunOut& direct = direct_run_for_video();
  // In the 3.4 s scan: a 0.5 s stall at 0.8 s; 10 frames sent twice from 1.8 s; a frame torn
  // off at 2.6 s (the link is down 0.1 s after it).
  const VideoRun v = run_video_rig("video_faults", {"stall@0.8:0.5", "double@1.8:10", "torn@2.6"});
  EXPECT_EQ(v.video_rc, 0);
  const std::string& s = v.out.summary;
  const double fps = 30;  // the quick scan's
  std::printf("[ video+can faults ] %s\n", s.substr(s.find("\"source_counters\""), 200).c_str());
  // Each of the 10 doubled frames had its second copy sent half a period after the first, or
  // skipped by the writer because it would have left late (counted by it).
  EXPECT_EQ(v.doubled + v.copies_late, 10u) << v.video_log;
  // A second copy arrives half a period after the first: too far from any pulse, or at the
  // pulse its first copy took. Either way it is not used. (A frame held up on the reader's
  // side of a loaded machine is refused the same way, hence the small allowance.)
  const std::uint64_t refused =
      summary_counter(s, "repeated_frame_sync") + summary_counter(s, "no_pulse_near");
  EXPECT_GE(refused, v.doubled);
  EXPECT_LE(refused, v.doubled + 3);
  EXPECT_EQ(summary_counter(s, "no_frame_sync"), refused);  // the grabber counted each one
  // The stall's 15 frames, the torn one and the ~3 of the link's 0.1 s outage never arrive,
  // nor those the simulated scanner dropped itself (writer_lost, counted).
  EXPECT_GE(summary_counter(s, "pulses_without_frame"), static_cast<std::uint64_t>(0.5 * fps) + 1);
  EXPECT_LE(summary_counter(s, "pulses_without_frame"),
            static_cast<std::uint64_t>(0.5 * fps) + 6 + (refused - v.doubled) + v.writer_lost);
  EXPECT_EQ(summary_counter(s, "stream_reopens"), 1u);
  EXPECT_GE(summary_counter(s, "stream_breaks"), 1u);
  EXPECT_EQ(v.out.totals.in, v.out.totals.used + v.out.totals.dropped);
  // What arrived lies where the direct run put it: no frame took a wrong pulse.
  const test::CloudDiff d = test::compare_clouds(direct, v.out);
  EXPECT_LE(static_cast<double>(d.missing), 1e-3 * static_cast<double>(direct.voxels.size()));
}

TEST(VideoCanEndToEnd, SimVideoRefusesABadFaultWithItsName) {
  if (ECHOSIGHT_SANITIZER_RUN)
    GTEST_SKIP() << "starts a tool, and the sanitizer builds build no tools (docs/testing.md)";
  const std::string log = testing::TempDir() + "/sim_video_bad_fault.log";
  for (const char* bad : {"nonsense@1", "stall@-1", "double@2:x", "torn"}) {
    const std::string cmd = std::string(ECHOSIGHT_SIM_VIDEO_PATH) + " --out " + testing::TempDir() +
                            "/unused.y4m --fault '" + bad + "' > " + log + " 2>&1";
    const int st = std::system(cmd.c_str());
    ASSERT_TRUE(WIFEXITED(st)) << bad;
    EXPECT_EQ(WEXITSTATUS(st), 2) << bad;
    std::FILE* f = std::fopen(log.c_str(), "r");
    char buf[512] = {};
    const std::size_t n = f ? std::fread(buf, 1, sizeof buf - 1, f) : 0;
    if (f) std::fclose(f);
    EXPECT_NE(std::string(buf, n).find(std::string("\"") + bad + "\""), std::string::npos)
        << bad << ": " << std::string(buf, n);
  }
}

TEST(VideoCanEndToEnd, SimVideoRefusesABadRenderAheadWithItsName) {
  if (ECHOSIGHT_SANITIZER_RUN)
    GTEST_SKIP() << "starts a tool, and the sanitizer builds build no tools (docs/testing.md)";
  const std::string log = testing::TempDir() + "/sim_video_bad_render_ahead.log";
  for (const char* bad : {"0", "-3", "2000", "abc"}) {
    const std::string cmd = std::string(ECHOSIGHT_SIM_VIDEO_PATH) + " --out " + testing::TempDir() +
                            "/unused.y4m --render-ahead '" + bad + "' > " + log + " 2>&1";
    const int st = std::system(cmd.c_str());
    ASSERT_TRUE(WIFEXITED(st)) << bad;
    EXPECT_NE(WEXITSTATUS(st), 0) << bad;
    std::FILE* f = std::fopen(log.c_str(), "r");
    char buf[512] = {};
    const std::size_t n = f ? std::fread(buf, 1, sizeof buf - 1, f) : 0;
    if (f) std::fclose(f);
    const std::string out(buf, n);
    EXPECT_NE(out.find("--render-ahead"), std::string::npos) << bad << ": " << out;
    EXPECT_NE(out.find(bad), std::string::npos) << bad << ": " << out;
  }
}
