// Issue #24 items 1-3: echosightd --record / --replay as a user runs them.
// - A recording replayed with its recorded config reproduces the live run's cloud and map bit
//   for bit; an independent reader (@mcap/core and ROS 2 CDR from npm, tests/mcap/read_mcap.mjs)
//   reads it through its summary and indexes and decodes every channel.
// - kill -9 mid-recording: the file is readable up to its last complete chunk, by the
//   independent reader and by echosight's own, which agree on every channel's count.
// - A disk that fills stops the recording with one error; the scan goes on and its outputs are
//   written. A truncated recording replays up to the damage, which is named; a foreign file is
//   refused.
#include <gtest/gtest.h>
#include <signal.h>
#include <spawn.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <map>
#include <string>
#include <vector>

#include "pipeline/config/config.h"
#include "pipeline/mcap/mcap_reader.h"
#include "tests/unit/plus_test_data.h"
#include "tests/unit/shell.h"
#include "tests/unit/test_scans.h"

namespace fs = std::filesystem;
using echosight::test::run_shell;

namespace {

fs::path record_dir(const char* name) {
  const fs::path d = fs::temp_directory_path() / name;
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

const std::string kDaemon = ECHOSIGHTD_PATH;

// Half the quick scan (about 5 s at 60 frames/s): enough chunks for every case. The sanitizer
// suites, where the renderer runs ~7x slower, scan a quarter (about 150 frames) unless a test
// needs the file to grow past a size, with one ray across the slice (tests/unit/test_scans.h).
constexpr double kHalfQuickScan = 0.3;
constexpr double kTestPassScale = ECHOSIGHT_SANITIZER_RUN ? 0.15 : kHalfQuickScan;

std::string quick_config(const fs::path& d, const std::string& extra = "",
                         double pass_scale = kTestPassScale) {
  const fs::path cfg = d / "c.toml";
  std::ofstream(cfg) << "[sim]\npreset = \"quick\"\n"
                     << echosight::test::sanitizer_render_toml()
                     << "[sim.trajectory]\npass_length_scale = " << pass_scale
                     << "\n[inference]\nenabled = false\n"
                     << extra;
  return cfg.string();
}

// tests/mcap/read_mcap.mjs's JSON for a file (mode "" or "--indexed").
std::string independent_read(const std::string& file, const std::string& mode) {
  const std::string dir = std::string(ECHOSIGHT_SOURCE_DIR) + "/tests/mcap";
  if (!fs::exists(dir + "/node_modules/@mcap/core")) {
    ADD_FAILURE() << dir << "/node_modules is missing: scripts/setup installs it (npm ci)";
    return "";
  }
  const auto r = run_shell("node " + dir + "/read_mcap.mjs " + file + " " + mode);
  EXPECT_EQ(r.code, 0) << r.output;
  return r.output;
}

// The number after "KEY": in a JSON text (after `within`, if given), -1 if absent.
long long json_int(const std::string& js, const std::string& key, const std::string& within = "") {
  std::size_t from = 0;
  if (!within.empty()) {
    from = js.find("\"" + within + "\"");
    if (from == std::string::npos) return -1;
  }
  const std::size_t at = js.find("\"" + key + "\":", from);
  if (at == std::string::npos) return -1;
  return std::atoll(js.c_str() + at + key.size() + 3);
}

std::map<std::string, long long> own_counts(const std::string& file, std::string* damage) {
  echosight::mcap::McapReader r(file);
  echosight::mcap::MessageView m;
  std::map<std::uint16_t, long long> by_id;
  while (r.next(&m)) ++by_id[m.channel];
  std::map<std::string, long long> out;
  for (const auto& c : r.channels()) out[c.topic] = by_id[c.id];
  *damage = r.damage();
  return out;
}

}  // namespace

TEST(RecordDaemon, ReplayReproducesTheCloudBitForBitAndAnIndependentReaderReadsIt) {
  const fs::path d = record_dir("es_record_replay");
  const std::string cfg = quick_config(d);
  const std::string rec = (d / "session.mcap").string();
  const auto live = run_shell(kDaemon + " --config " + cfg + " --fast -q --out " +
                              (d / "live").string() + " --record " + rec);
  ASSERT_EQ(live.code, 0) << live.output;
  const std::string summary = echosight::test::slurp((d / "live/summary.json").string());
  const long long used = json_int(summary, "used", "frames");
  ASSERT_GT(used, 100) << summary.substr(0, 400);
  EXPECT_EQ(json_int(summary, "frames", "record"), used) << "an unpaced run records every frame";
  // Frames and poses wait for the recorder in an unpaced run; point batches never hold the map
  // back, so a busy recorder may miss some (counted).
  const long long points_missed = json_int(summary, "dropped", "record");

  const auto replay =
      run_shell(kDaemon + " --replay " + rec + " --fast -q --out " + (d / "replay").string());
  ASSERT_EQ(replay.code, 0) << replay.output;
  EXPECT_NE(replay.output.find("replaying " + rec + " (recorded: config_path = " + cfg),
            std::string::npos)
      << replay.output;
  for (const char* f : {"cloud.ply", "cloud.pcd", "map.ply"}) {
    const std::string a = echosight::test::slurp((d / "live" / f).string());
    const std::string b = echosight::test::slurp((d / "replay" / f).string());
    EXPECT_GT(a.size(), 1000u) << f;
    EXPECT_TRUE(a == b) << f << " differs between the live run and its replay";
  }
  const std::string rs = echosight::test::slurp((d / "replay/summary.json").string());
  EXPECT_EQ(json_int(rs, "used", "frames"), used);
  EXPECT_NE(rs.find("\"frame_source\": \"mcap\""), std::string::npos) << rs.substr(0, 300);

  // The independent reader, through the summary section and the indexes.
  const std::string js = independent_read(rec, "--indexed");
  EXPECT_EQ(js.find("\"error\""), std::string::npos) << js.substr(0, 2000);
  EXPECT_NE(js.find("\"complete\":true"), std::string::npos) << js.substr(0, 400);
  EXPECT_EQ(json_int(js, "/echosight/frames", "messages"), used) << js.substr(0, 400);
  EXPECT_EQ(json_int(js, "/echosight/frame_points", "messages"), used - points_missed);
  EXPECT_GT(json_int(js, "/echosight/probe_pose", "messages"), used);
  EXPECT_GE(json_int(js, "/echosight/status", "messages"), 1);
  EXPECT_EQ(json_int(js, "statistics_messages"), json_int(summary, "messages", "record"));
  EXPECT_NE(js.find("\"/echosight/frames\":\"sensor_msgs/msg/Image\""), std::string::npos);
  EXPECT_NE(js.find("\"/echosight/probe_pose\":\"geometry_msgs/msg/PoseStamped\""),
            std::string::npos);
  EXPECT_NE(js.find("\"encoding\":\"mono8\""), std::string::npos);
  EXPECT_NE(js.find("\"attachments\":[\"config.toml\"]"), std::string::npos);
  EXPECT_NE(js.find("\"metadata\":[\"echosight.session\"]"), std::string::npos);
}

TEST(RecordDaemon, SigkillLeavesAFileReadableUpToItsLastCompleteChunk) {
  const fs::path d = record_dir("es_record_kill");
  const std::string cfg = quick_config(d, "[record]\nflush_s = 0.5\n", kHalfQuickScan);
  const std::string rec = (d / "killed.mcap").string();
  // Paced (the scanner's rate) until the file has grown past a few chunks, then SIGKILL: no
  // chance to write the summary.
  const auto r = run_shell(
      "(" + kDaemon + " --config " + cfg + " --no-realtime -q --out " + (d / "out").string() +
      " --record " + rec + " & pid=$!; for i in $(seq 600); do [ $(stat -c %s " + rec +
      " 2>/dev/null || echo 0) -gt 20000000 ] && break; sleep 0.1; done; sleep 1; kill -9 $pid; "
      "wait $pid; echo rc=$?)");
  timespec killed{};  // within milliseconds of the kill, on the daemon's clock (CLOCK_MONOTONIC)
  clock_gettime(CLOCK_MONOTONIC, &killed);
  ASSERT_NE(r.output.find("rc=137"), std::string::npos) << r.output;
  std::string damage;
  const auto own = own_counts(rec, &damage);
  EXPECT_NE(damage.find("truncated"), std::string::npos) << damage;
  EXPECT_GT(own.at("/echosight/frames"), 20);
  const std::string js = independent_read(rec, "");
  EXPECT_EQ(js.find("\"error\""), std::string::npos) << js.substr(0, 2000);
  EXPECT_NE(js.find("\"complete\":false"), std::string::npos) << js.substr(0, 300);
  for (const auto& [topic, n] : own)
    EXPECT_EQ(json_int(js, topic, "messages"), n) << topic << " counted differently\n"
                                                  << js.substr(0, 600);
  // The loss: the time from the last frame in the file to the kill (stated, not asserted: it
  // depends on how busy the machine was; the flush period bounds it on a quiet one).
  echosight::mcap::McapReader rd(rec);
  echosight::mcap::MessageView m;
  std::uint64_t last = 0;
  const auto* frames = static_cast<const echosight::mcap::ChannelInfo*>(nullptr);
  while (rd.next(&m)) {
    if (!frames) frames = rd.channel("/echosight/frames");
    if (frames && m.channel == frames->id) last = m.log_time;
  }
  std::printf(
      "[ record ] killed recording: %lld frames kept; the last captured %.2f s before "
      "the kill\n",
      own.at("/echosight/frames"),
      (static_cast<double>(killed.tv_sec) * 1e9 + static_cast<double>(killed.tv_nsec) -
       static_cast<double>(last)) /
          1e9);
}

TEST(RecordDaemon, ADiskThatFillsStopsTheRecordingAndTheScanGoesOn) {
  const fs::path d = record_dir("es_record_full");
  const std::string cfg = quick_config(d, "", kHalfQuickScan);  // well past the 30 MB limit
  const std::string rec = (d / "full.mcap").string();
  // A 30 MB file size limit stands in for a full disk (write fails with EFBIG, as ENOSPC).
  const auto r = run_shell("(trap '' XFSZ; ulimit -f 30000; exec " + kDaemon + " --config " + cfg +
                           " --fast -q --out " + (d / "out").string() + " --record " + rec + ")");
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_NE(r.output.find("recording stopped: recording " + rec + ": write: File too large"),
            std::string::npos)
      << r.output;
  const std::string s = echosight::test::slurp((d / "out/summary.json").string());
  EXPECT_NE(s.find("\"failed\": true"), std::string::npos) << s.substr(s.find("\"record\""), 400);
  EXPECT_GT(json_int(s, "used", "frames"), json_int(s, "frames", "record"));
  EXPECT_GT(json_int(s, "dropped", "record"), 0);
  EXPECT_GT(fs::file_size(d / "out/cloud.ply"), 100000u) << "the scan went on to its end";
  std::string damage;
  const auto own = own_counts(rec, &damage);
  EXPECT_GT(own.at("/echosight/frames"), 0);
  EXPECT_NE(damage.find("truncated"), std::string::npos) << damage;
}

TEST(RecordDaemon, ATruncatedRecordingReplaysUpToTheDamageAndAForeignFileIsRefused) {
  const fs::path d = record_dir("es_record_truncated");
  const std::string cfg = quick_config(d);
  const std::string rec = (d / "s.mcap").string();
  ASSERT_EQ(run_shell(kDaemon + " --config " + cfg + " --fast -q --out " + (d / "a").string() +
                      " --record " + rec)
                .code,
            0);
  const std::string full_summary = echosight::test::slurp((d / "a/summary.json").string());
  fs::resize_file(rec, fs::file_size(rec) / 2);
  const auto r = run_shell(kDaemon + " --replay " + rec + " --fast -q --out " + (d / "b").string());
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_NE(r.output.find("source ended early: " + rec + ": byte "), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("truncated"), std::string::npos) << r.output;
  const std::string s = echosight::test::slurp((d / "b/summary.json").string());
  const long long half = json_int(s, "used", "frames");
  EXPECT_GT(half, 10);
  EXPECT_LT(half, json_int(full_summary, "used", "frames"));
  EXPECT_NE(s.find("\"mcap_damaged\": 1"), std::string::npos) << s.substr(0, 800);

  std::ofstream(d / "x.mcap") << "ply\nformat ascii 1.0\nend_header\n";
  const auto f =
      run_shell(kDaemon + " --replay " + (d / "x.mcap").string() + " --out " + (d / "c").string());
  EXPECT_EQ(f.code, 2) << f.output;
  EXPECT_NE(f.output.find("not an MCAP file"), std::string::npos) << f.output;
  const auto u = run_shell(kDaemon + " --config " + cfg + " --fast -q --out " + (d / "e").string() +
                           " --record /nonexistent-dir/r.mcap");
  EXPECT_EQ(u.code, 2) << u.output;
  EXPECT_NE(u.output.find("cannot create recording /nonexistent-dir/r.mcap"), std::string::npos)
      << u.output;
}

// With the CAN bridge as the pose source, the bridge's frames are recorded too
// (ros2_socketcan_msgs/msg/FdFrame on /echosight/can). The bridge simulator plays into one end
// of a socketpair, the daemon reads the other (as CanEndToEnd does).
TEST(RecordDaemon, TheBridgesCanFramesAreRecordedWhenItIsThePoseSource) {
  if (ECHOSIGHT_SANITIZER_RUN)
    GTEST_SKIP() << "the bridge simulator is not built in the sanitizer suites";
  const fs::path d = record_dir("es_record_can");
  const std::string cfg = quick_config(d);
  const std::string rec = (d / "can.mcap").string();
  int sv[2];
  ASSERT_EQ(::socketpair(AF_UNIX, SOCK_SEQPACKET, 0, sv), 0);
  const auto spawn = [&](int fd, int as, std::vector<std::string> args) {
    posix_spawn_file_actions_t fa;
    posix_spawn_file_actions_init(&fa);
    posix_spawn_file_actions_adddup2(&fa, fd, as);
    std::vector<char*> argv;
    for (auto& a : args) argv.push_back(a.data());
    argv.push_back(nullptr);
    pid_t pid = 0;
    EXPECT_EQ(posix_spawn(&pid, argv[0], &fa, nullptr, argv.data(), environ), 0);
    posix_spawn_file_actions_destroy(&fa);
    return pid;
  };
  const std::string start =
      std::to_string(static_cast<long long>(std::chrono::duration_cast<std::chrono::nanoseconds>(
                                                std::chrono::steady_clock::now().time_since_epoch())
                                                .count()) +
                     1'500'000'000LL);
  const pid_t daemon =
      spawn(sv[1], 4,
            {kDaemon, "--config", cfg, "--pose-source", "can:fd:4", "--out", (d / "out").string(),
             "-q", "--no-realtime", "--duration", "4", "--record", rec});
  const pid_t bridge = spawn(sv[0], 3,
                             {ECHOSIGHT_BRIDGE_SIM_PATH, "--config", cfg, "--fd", "3", "--duration",
                              "3", "--start-ns", start});
  ::close(sv[0]);
  ::close(sv[1]);
  int st = 0;
  ASSERT_EQ(waitpid(bridge, &st, 0), bridge);
  EXPECT_TRUE(WIFEXITED(st) && WEXITSTATUS(st) == 0);
  ASSERT_EQ(waitpid(daemon, &st, 0), daemon);
  ASSERT_TRUE(WIFEXITED(st) && WEXITSTATUS(st) == 0) << "echosightd exit " << st;
  const std::string s = echosight::test::slurp((d / "out/summary.json").string());
  const long long can = json_int(s, "can_frames", "record");
  EXPECT_GT(can, 300) << s.substr(s.find("\"record\""), 300);  // 3 s of 125 Hz poses x 4 frames
  std::string damage;
  const auto own = own_counts(rec, &damage);
  EXPECT_EQ(own.at("/echosight/can"), can);
  EXPECT_GT(own.at("/echosight/frames"), 0);
  const std::string js = independent_read(rec, "--indexed");
  EXPECT_EQ(js.find("\"error\""), std::string::npos) << js.substr(0, 2000);
  EXPECT_NE(js.find("\"/echosight/can\":\"ros2_socketcan_msgs/msg/FdFrame\""), std::string::npos)
      << js.substr(0, 800);
  EXPECT_EQ(json_int(js, "/echosight/can", "messages"), can);
}

TEST(RecordConfig, RecordKeysAreReadAndBadOnesNamed) {
  const fs::path d = record_dir("es_record_cfg");
  std::ofstream(d / "ok.toml") << "[record]\npath = \"s.mcap\"\nflush_s = 0.25\ncompression = "
                                  "\"none\"\nframes = false\n[threads.recorder]\ncore = 0\n"
                                  "[frames]\nsource = \"mcap\"\npath = \"in.mcap\"\n"
                                  "[poses]\nsource = \"mcap\"\n";
  const echosight::ConfigResult ok = echosight::load_config((d / "ok.toml").string());
  ASSERT_TRUE(ok.errors.empty()) << ok.errors[0];
  EXPECT_EQ(ok.config.record.path, (d / "s.mcap").string());
  EXPECT_DOUBLE_EQ(ok.config.record.flush_s, 0.25);
  EXPECT_EQ(ok.config.record.compression, "none");
  EXPECT_FALSE(ok.config.record.frames);
  EXPECT_EQ(ok.config.thread("recorder").core, 0);
  EXPECT_EQ(ok.config.poses.path, (d / "in.mcap").string()) << "poses default to frames.path";
  std::ofstream(d / "bad.toml") << "[record]\nflush_s = 0\ncompression = \"lz5\"\nflsh_s = 1\n";
  const echosight::ConfigResult bad = echosight::load_config((d / "bad.toml").string());
  std::string all;
  for (const auto& e : bad.errors) all += e + "\n";
  EXPECT_NE(all.find("record.flush_s"), std::string::npos) << all;
  EXPECT_NE(all.find("record.compression"), std::string::npos) << all;
  EXPECT_NE(all.find("did you mean record.flush_s"), std::string::npos) << all;
}
