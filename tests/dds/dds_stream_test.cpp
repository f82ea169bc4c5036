// The daemon and an independent subscriber process (echosight-headset) on loopback, as deployed:
// every per-frame batch arrives, in order; no subscriber at all also works (DdsStream). What
// other subscribers do leaves the daemon unaffected: a late joiner gets the current scene, one
// killed and restarted or one too slow to keep up costs the daemon nothing (DdsSubscribers).
// Two suites so that the wall-clock group, which runs two at a time (scripts/test), can share
// them out.
#include <gtest/gtest.h>
#include <signal.h>

#include <fstream>

#include "pipeline/runtime/clock.h"
#include "tests/dds/child_process.h"

using namespace echosight::test;

namespace {

const std::string kDaemon = ECHOSIGHTD_PATH;
const std::string kHeadset = ECHOSIGHT_HEADSET_PATH;
// The long stream: a scan of 30 s of frames at 60 frames/s (the 30 s; 0.3 of the
// default passes is 1805 frames) that ends by itself, so what is checked is counted whatever
// the machine's speed: every frame of the scan is used, published and received. (These tests
// run in the plain build only: the sanitizer builds leave the wall-clock tests out.)
constexpr double kStreamSeconds = 30.0;
const char* const kStreamScan = "[sim.trajectory]\npass_length_scale = 0.3\n";

// A 60 frames/s simulated scan publishing on `domain`; extra TOML lines appended to [dds].
// The scan is drawn without speckle or analog noise and with one ray across the slice (about
// a third of the default image model's cost): the simulator renders on the daemon's grabber
// thread, and at 60 frames/s the full model has rendered at only 35-48 frames/s on the
// 2-core machines when the shared host is slow (2026-12-20), which is the renderer's speed,
// not the DDS path's that these tests check.
std::string write_config(const std::string& dir, int domain, const std::string& extra = "") {
  const std::string path = dir + "/daemon.toml";
  std::ofstream(path) << "[sim]\nfps = 60.0\nnoise = false\n[sim.render]\nelevation_rays = 1\n"
                      << "[dds]\nenabled = true\ndomain_id = " << domain << "\n"
                      << extra;
  return path;
}

// duration < 0: until the scan ends.
std::vector<std::string> daemon_args(const std::string& cfg, const std::string& out,
                                     double duration) {
  std::vector<std::string> a = {kDaemon, "--config", cfg, "--out", out, "--no-realtime", "-q"};
  if (duration >= 0) a.insert(a.end(), {"--duration", std::to_string(duration)});
  return a;
}

std::vector<std::string> headset_args(const std::string& out, int domain, double duration) {
  return {kHeadset,
          "--out",
          out,
          "--duration",
          std::to_string(duration),
          "--domain",
          std::to_string(domain),
          "--png-period",
          "0"};
}

}  // namespace

TEST(DdsStream, EveryFrameBatchArrivesInOrderAt60FramesPerSecond) {
  const int domain = 11;
  const std::string dir = fresh_dir("stream");
  // The daemon waits (dds.match_wait_s) for the headset before the scan starts, so the stream
  // is complete from the first frame (the topic is volatile).
  const std::string cfg =
      write_config(dir, domain, std::string("match_wait_s = 20.0\n") + kStreamScan);
  // The headset outlives the scan: it is stopped once the daemon has exited.
  std::vector<std::string> hs_args = headset_args(dir + "/hs", domain, 600);
  hs_args.insert(hs_args.end(), {"--status-log", dir + "/status.jsonl"});
  ChildProcess headset(hs_args, dir + "/headset.log");
  const echosight::TimeNs t0 = echosight::monotonic_ns();
  ChildProcess daemon(daemon_args(cfg, dir + "/d", -1), dir + "/daemon.log");
  ASSERT_EQ(daemon.wait(kStreamSeconds * 4 + 60), 0) << slurp(dir + "/daemon.log");
  const double wall_s = 1e-9 * static_cast<double>(echosight::monotonic_ns() - t0);
  sleep_s(1.0);  // the last samples in flight
  headset.signal(SIGTERM);
  ASSERT_EQ(headset.wait(20), 0) << slurp(dir + "/headset.log");

  const std::string summary = slurp(dir + "/d/summary.json");
  const std::string dds = slurp(dir + "/d/dds.json");
  const std::string lat = slurp(dir + "/hs/latency.json");
  const double used = json_number(summary, "used", "frames");
  const double published = json_number(dds, "batches_published");
  const double received = json_number(lat, "received", "frame_points");
  // Counted, not timed: the scan's frames (its length at 60 frames/s), all of them used. How fast
  // the renderer kept up is the machine's speed (printed; the DDS bench measures the path).
  const double frames_in = json_number(summary, "in", "frames");
  EXPECT_GE(frames_in, 60 * kStreamSeconds - 2) << summary;
  EXPECT_GE(used, frames_in - 1) << "the frame whose poses never came may drop\n" << summary;
  std::printf("[ stream ] %.0f frames in %.1f s (%.1f frames/s, the scan's rate 60)\n", used,
              wall_s, used / wall_s);
  EXPECT_EQ(json_number(dds, "batches_skipped"), 0) << dds;
  EXPECT_EQ(json_number(dds, "write_errors"), 0) << dds;
  EXPECT_EQ(published, used) << "every frame in the map is published\n" << dds;
  EXPECT_EQ(received, published) << "every published batch arrives\n" << lat;
  EXPECT_EQ(json_number(lat, "out_of_order", "frame_points"), 0) << lat;
  EXPECT_EQ(json_number(lat, "malformed", "frame_points"), 0) << lat;
  EXPECT_EQ(json_number(lat, "joined", "frame_trace"), 0) << "the trace topic is off by default\n"
                                                          << lat;
  // Poses are keep-last-1 (only the newest matters to the glasses): most, not all, arrive.
  EXPECT_GT(json_number(lat, "received", "probe_pose"), 0.5 * published) << lat;

  // The status log: a line per status sample, each naming every drop reason and source
  // counter; the reasons never add up to more than the frames not (yet) used.
  std::ifstream status_log(dir + "/status.jsonl");
  int lines = 0;
  for (std::string line; std::getline(status_log, line); ++lines) {
    ASSERT_NE(line.find("\"grabber.bad_size\": "), std::string::npos) << line;
    ASSERT_NE(line.find("\"synchronizer.pose_gap\": "), std::string::npos) << line;
    ASSERT_NE(line.find("\"echo_filter.no_echo\": "), std::string::npos) << line;
    double reasons = 0;
    for (const char* r :
         {"grabber.bad_size", "grabber.bad_type", "grabber.corrupt", "grabber.bad_timestamp",
          "grabber.no_frame_sync", "grabber.stale_in_pipe", "grabber.no_buffer",
          "synchronizer.no_pose_in_time", "synchronizer.pose_gap", "synchronizer.before_first_pose",
          "synchronizer.poses_ended", "synchronizer.overload", "echo_filter.no_echo"}) {
      const double v = json_number(line, r);
      ASSERT_GE(v, 0) << r << " missing from " << line;
      reasons += v;
    }
    EXPECT_LE(reasons, json_number(line, "frames_in") - json_number(line, "frames_used")) << line;
  }
  EXPECT_GE(lines, kStreamSeconds - 3) << "about one status a second";
}

TEST(DdsSubscribers, LateJoinerGetsTheCurrentScene) {
  const int domain = 12;
  const std::string dir = fresh_dir("late");
  const std::string cfg = write_config(dir, domain, "scene_rate_hz = 2.0\n");
  ChildProcess daemon(daemon_args(cfg, dir + "/d", 10), dir + "/daemon.log");
  sleep_s(5.0);
  ASSERT_TRUE(daemon.running()) << slurp(dir + "/daemon.log");
  ChildProcess late(headset_args(dir + "/hs", domain, 2.0), dir + "/headset.log");
  ASSERT_EQ(late.wait(30), 0) << slurp(dir + "/headset.log");
  ASSERT_EQ(daemon.wait(60), 0) << slurp(dir + "/daemon.log");
  const std::string lat = slurp(dir + "/hs/latency.json");
  EXPECT_GE(json_number(lat, "received", "scene"), 1) << lat;
  EXPECT_GT(json_number(lat, "points", "scene"), 1000) << "the scene of a scan 5 s in has voxels\n"
                                                       << lat;
  // The first scene a joiner gets is the newest one the daemon holds, not an early one: one from
  // the scan's first second would be over 4 s old on receipt 5 s in. The newest is one scene
  // period (0.5 s) plus transport old, plus however far the 60 frames/s simulated scan has
  // rendered behind real time by then (0.7 to 1.1 s on the 2-core machines), so the bound sits
  // between the two.
  EXPECT_LT(json_number(lat, "max_ms", "scene"), 3000.0) << lat;
  EXPECT_GE(json_number(lat, "received", "status"), 1) << "status is kept for late joiners too\n"
                                                       << lat;
}

TEST(DdsSubscribers, SubscriberKilledAndRestartedLeavesTheDaemonUnaffected) {
  const int domain = 13;
  const std::string dir = fresh_dir("restart");
  const std::string cfg = write_config(dir, domain, "match_wait_s = 20.0\n");
  ChildProcess first(headset_args(dir + "/hs1", domain, 30), dir + "/headset1.log");
  ChildProcess daemon(daemon_args(cfg, dir + "/d", 8), dir + "/daemon.log");
  sleep_s(2.5);
  first.signal(SIGKILL);
  EXPECT_EQ(first.wait(10), 128 + SIGKILL);
  sleep_s(1.0);
  ChildProcess second(headset_args(dir + "/hs2", domain, 30), dir + "/headset2.log");
  ASSERT_EQ(daemon.wait(60), 0) << slurp(dir + "/daemon.log");
  sleep_s(0.5);
  second.signal(SIGTERM);
  ASSERT_EQ(second.wait(20), 0) << slurp(dir + "/headset2.log");

  const std::string summary = slurp(dir + "/d/summary.json");
  const std::string dds = slurp(dir + "/d/dds.json");
  // Stopping by --duration may drop the frame whose poses never came (poses_ended); nothing else.
  EXPECT_EQ(json_number(summary, "dropped_total", "frames") -
                json_number(summary, "poses_ended", "dropped"),
            0)
      << summary;
  EXPECT_EQ(json_number(dds, "batches_published"), json_number(summary, "used", "frames")) << dds;
  EXPECT_EQ(json_number(dds, "batches_skipped"), 0) << dds;
  EXPECT_EQ(json_number(dds, "write_errors"), 0) << dds;
  const std::string lat = slurp(dir + "/hs2/latency.json");
  EXPECT_GT(json_number(lat, "received", "frame_points"), 60)
      << "the restarted subscriber receives\n"
      << lat;
  EXPECT_EQ(json_number(lat, "out_of_order", "frame_points"), 0) << lat;
}

TEST(DdsStream, NoSubscriberAtAllWorks) {
  const int domain = 14;
  const std::string dir = fresh_dir("nosub");
  const std::string cfg = write_config(dir, domain);
  ChildProcess daemon(daemon_args(cfg, dir + "/d", 3), dir + "/daemon.log");
  ASSERT_EQ(daemon.wait(60), 0) << slurp(dir + "/daemon.log");
  const std::string summary = slurp(dir + "/d/summary.json");
  const std::string dds = slurp(dir + "/d/dds.json");
  EXPECT_GT(json_number(summary, "used", "frames"), 100) << summary;
  EXPECT_EQ(json_number(dds, "batches_published"), json_number(summary, "used", "frames")) << dds;
  EXPECT_EQ(json_number(dds, "write_errors"), 0) << dds;
  EXPECT_GE(json_number(dds, "status_published"), 2) << dds;
}

// dds.frame_trace: every batch the headset receives pairs with its stage stamps, which run in
// pipeline order from capture to receipt; the legs add up to the capture-to-headset latency.
// The stamps of both processes are on this host's CLOCK_MONOTONIC, so each lies inside the
// test's own span of it. (How long the legs take is the DDS bench's figure, not a test's: at
// 60 frames/s the simulated scan renders behind real time on a slow machine, which shows up
// here as a growing capture-to-grab leg, correctly.)
TEST(DdsStream, FrameTraceSplitsEveryBatchByStage) {
  const int domain = 17;
  const echosight::TimeNs test_start_ns = echosight::monotonic_ns();
  const std::string dir = fresh_dir("trace");
  const std::string cfg = write_config(dir, domain, "match_wait_s = 20.0\nframe_trace = true\n");
  std::vector<std::string> hs_args = headset_args(dir + "/hs", domain, 40);
  hs_args.insert(hs_args.end(), {"--trace-log", dir + "/trace.csv"});
  ChildProcess headset(hs_args, dir + "/headset.log");
  ChildProcess daemon(daemon_args(cfg, dir + "/d", 6), dir + "/daemon.log");
  ASSERT_EQ(daemon.wait(60), 0) << slurp(dir + "/daemon.log");
  sleep_s(1.0);
  headset.signal(SIGTERM);
  ASSERT_EQ(headset.wait(20), 0) << slurp(dir + "/headset.log");
  const echosight::TimeNs test_end_ns = echosight::monotonic_ns();

  const std::string lat = slurp(dir + "/hs/latency.json");
  const double received = json_number(lat, "received", "frame_points");
  ASSERT_GT(received, 200) << lat;
  EXPECT_EQ(json_number(lat, "joined", "frame_trace"), received) << lat;
  EXPECT_EQ(json_number(lat, "batches_without_trace", "frame_trace"), 0) << lat;
  EXPECT_EQ(json_number(lat, "traces_without_batch", "frame_trace"), 0) << lat;
  std::ifstream csv(dir + "/trace.csv");
  std::string line;
  std::getline(csv, line);
  EXPECT_EQ(line,
            "frame_seq,capture_ns,grabbed_ns,synced_ns,echoed_ns,projected_ns,hashed_ns,"
            "write_ns,received_ns,points");
  int rows = 0;
  unsigned long long prev_seq = 0;
  while (std::getline(csv, line)) {
    unsigned long long seq;
    long long t[8];
    unsigned points;
    ASSERT_EQ(std::sscanf(line.c_str(), "%llu,%lld,%lld,%lld,%lld,%lld,%lld,%lld,%lld,%u", &seq,
                          &t[0], &t[1], &t[2], &t[3], &t[4], &t[5], &t[6], &t[7], &points),
              10)
        << line;
    for (int i = 0; i < 7; ++i) EXPECT_LE(t[i], t[i + 1]) << "stamp " << i << " in " << line;
    EXPECT_GE(t[0], test_start_ns) << "captured after the test began: " << line;
    EXPECT_LE(t[7], test_end_ns) << "received before the test ended: " << line;
    EXPECT_GT(points, 0u) << line;
    if (rows++) {
      EXPECT_GT(seq, prev_seq) << line;
    }
    prev_seq = seq;
  }
  EXPECT_EQ(rows, received);
}

// A subscriber that cannot keep up (it spends 50 ms on every batch of a 60 frames/s stream)
// falls behind on its own: the daemon skips nothing and a steady subscriber still gets all.
TEST(DdsSubscribers, SlowSubscriberSlowsNeitherTheDaemonNorASteadySubscriber) {
  const int domain = 18;
  const std::string dir = fresh_dir("slow");
  const std::string cfg = write_config(dir, domain, "match_wait_s = 20.0\n");
  std::vector<std::string> slow_args = headset_args(dir + "/slow", domain, 40);
  slow_args.insert(slow_args.end(), {"--slow-ms", "50"});
  ChildProcess slow(slow_args, dir + "/slow.log");
  ChildProcess steady(headset_args(dir + "/steady", domain, 40), dir + "/steady.log");
  sleep_s(1.0);  // both matched before the daemon's match wait ends (it waits for one)
  ChildProcess daemon(daemon_args(cfg, dir + "/d", 8), dir + "/daemon.log");
  ASSERT_EQ(daemon.wait(60), 0) << slurp(dir + "/daemon.log");
  sleep_s(1.0);
  steady.signal(SIGTERM);
  slow.signal(SIGTERM);
  ASSERT_EQ(steady.wait(20), 0) << slurp(dir + "/steady.log");
  ASSERT_EQ(slow.wait(20), 0) << "a slow subscriber still stops on SIGTERM\n"
                              << slurp(dir + "/slow.log");

  const std::string dds = slurp(dir + "/d/dds.json");
  const double published = json_number(dds, "batches_published");
  EXPECT_EQ(json_number(dds, "batches_skipped"), 0) << dds;
  EXPECT_EQ(json_number(dds, "write_errors"), 0) << dds;
  const std::string s = slurp(dir + "/steady/latency.json");
  EXPECT_GE(json_number(s, "received", "frame_points"), published - 1) << s << dds;
  EXPECT_EQ(json_number(s, "out_of_order", "frame_points"), 0) << s;
  const std::string l = slurp(dir + "/slow/latency.json");
  const double slow_got = json_number(l, "received", "frame_points");
  EXPECT_GT(slow_got, 0) << l;
  EXPECT_LT(slow_got, 0.6 * published) << "the slow subscriber really fell behind\n" << l << dds;
}

// The headset's new inputs refuse what they cannot use, naming it, before touching DDS.
TEST(DdsStream, HeadsetRefusesAnUnwritableTraceLogAndANegativeSlowDown) {
  const std::string dir = fresh_dir("headset_args");
  struct Case {
    std::vector<std::string> extra;
    std::string names;
  };
  for (const Case& c : {Case{{"--trace-log", dir + "/no/such/dir/trace.csv"}, "--trace-log"},
                        Case{{"--slow-ms", "-5"}, "--slow-ms"}}) {
    std::vector<std::string> args = headset_args(dir + "/hs", 19, 5);
    args.insert(args.end(), c.extra.begin(), c.extra.end());
    ChildProcess hs(args, dir + "/headset.log");
    const int rc = hs.wait(20);
    EXPECT_NE(rc, 0) << c.names;
    EXPECT_NE(slurp(dir + "/headset.log").find(c.names), std::string::npos)
        << slurp(dir + "/headset.log");
  }
}
