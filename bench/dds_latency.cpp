// echosight_bench_dds: publish-to-receive latency over DDS on loopback, for the sample sizes the
// glasses get: a per-frame batch (PointCloud2, 256 points x 20 B), and scene snapshots of 10k
// and 100k voxels (28 B each, pipeline/dds/point_layout.h), each on its production topic QoS
// (dds/topics.h). The sender stamps header.stamp with the wall clock just before dds_write; a
// separate receiver process (this binary with --receive) takes the sample and records receive -
// stamp (one host, one clock): dds_latency_*.json. The sender also times each dds_write of a
// scene (dds_write_scene100k_*.json): how long the publisher's thread is held by one scene.
//
// Two cases for issue #23 (late joiners, scenes must not hold up the per-frame stream):
// - late_join_scene100k: a writer with the scene QoS (reliable, keep-last 1, transient-local)
//   has published one 100k-point scene; the receiver process then joins again and again, as a
//   headset started mid-scan does: a fresh participant and reader (the time from creating the
//   participant to the scene taken: dds_late_join_scene100k_*), and a fresh reader in a
//   participant that already exists (from creating the reader: dds_late_reader_scene100k_*).
//   Each received scene is compared byte for byte with what was written (details).
// - frame_with_scenes: the per-frame batch at 60 Hz while a second thread of the sender writes
//   100k scenes at 2 Hz on the scene topic, both to one receiver process
//   (dds_latency_frame_with_scenes_*).
//
// Anchor, run in the same bench for the same payload sizes and rates, with the same Cyclone
// profile (CYCLONEDDS_URI is inherited): Cyclone's own ddsperf ping/pong (KS topic, sequence of
// octets of the same size), whose round-trip time / 2 it reports as one-way latency; once with
// its default listener triggering (the sample handled on Cyclone's receive thread) and once with
// waitset triggering, which is how our receiver and echosight-headset take samples. For
// frame_with_scenes the anchor's pong process also subscribes to a ddsperf publisher of
// 2.8 MB samples at 2 Hz (`ddsperf pub 2Hz size ...` + `pong sub`), so ddsperf's small samples
// share the receiving process and socket with large ones as ours do. A round trip is not the
// same measurement as a stamp-to-take one-way time (the echo leg reaches a process that was busy
// a moment ago), so the per-frame batch is also measured as ddsperf measures: sent to a receiver
// that writes it straight back, round trip / 2 on the sender's clock (dds_rtt_half_frame_*.json).
// Targets (issue #5, #23): per-frame batches within 2x of ddsperf at the same size, against the
// waitset run; a late joiner has the 100k scene within 10 ms (p50). Reported, never asserted.
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <regex>
#include <sstream>
#include <thread>
#include <vector>

#include "bench/bench_common.h"
#include "pipeline/cli/cli_app.h"
#include "pipeline/dds/point_layout.h"
#include "pipeline/dds/topics.h"
#include "pipeline/dds/wall_clock.h"

using namespace echosight;
using namespace echosight::dds;
using namespace echosight::bench;

namespace {

enum class Kind { kOneWay, kLateJoin, kFrameWithScenes };

struct Case {
  const char* name;  // comparison stem
  const char* topic;
  bool scene;
  std::uint32_t points;
  double rate_hz;
  int samples;  // kLateJoin: joins of each of the two kinds
  Kind kind = Kind::kOneWay;
};
constexpr std::uint32_t kScenePoints = 100'000;
constexpr double kBackgroundSceneHz = 2.0;  // frame_with_scenes: scenes per second alongside
constexpr Case kCases[] = {
    {"frame", "rt/bench/frame_points", false, 256, 60.0, 600},
    {"scene10k", "rt/bench/scene10k", true, 10'000, 10.0, 100},
    {"scene100k", "rt/bench/scene100k", true, kScenePoints, 4.0, 40},
    {"late_join_scene100k", "rt/bench/scene_late", true, kScenePoints, 4.0, 20, Kind::kLateJoin},
    {"frame_with_scenes", "rt/bench/frame_points_ws", false, 256, 60.0, 600,
     Kind::kFrameWithScenes},
};
constexpr const char* kBackgroundSceneTopic = "rt/bench/scene_bg";

std::uint32_t payload_bytes(bool scene, std::uint32_t points) {
  return points * (scene ? kScenePointStep : kFramePointStep);
}
std::uint32_t payload_bytes(const Case& c) { return payload_bytes(c.scene, c.points); }

Qos qos_for(bool scene) { return scene ? scene_qos() : frame_points_qos(64); }
Qos qos_for(const Case& c) { return qos_for(c.scene); }

double percentile(std::vector<double> v, double q) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  const std::size_t k =
      std::min(v.size() - 1, static_cast<std::size_t>(q * static_cast<double>(v.size())));
  return v[k];
}

struct Stats {
  int count = 0;
  double p50 = 0, p99 = 0, max = 0;
};

Stats stats_of(const std::vector<double>& ms) {
  Stats s;
  if (ms.empty()) return s;
  s.count = static_cast<int>(ms.size());
  s.p50 = percentile(ms, 0.5);
  s.p99 = percentile(ms, 0.99);
  s.max = *std::max_element(ms.begin(), ms.end());
  return s;
}

std::ostream& operator<<(std::ostream& o, const Stats& s) {
  return o << s.count << " " << s.p50 << " " << s.p99 << " " << s.max << " ";
}
std::istream& operator>>(std::istream& i, Stats& s) {
  return i >> s.count >> s.p50 >> s.p99 >> s.max;
}

std::string echo_topic(const Case& c) { return std::string(c.topic) + "_echo"; }

// The bytes of a bench scene: a pattern that differs from byte to byte and from scene to scene
// (seq), so a receiver can tell a complete, correct sample from a truncated or stale one.
void fill_pattern(std::vector<std::uint8_t>& data, std::uint32_t seq) {
  for (std::size_t i = 0; i < data.size(); ++i)
    data[i] = static_cast<std::uint8_t>((i * 131u + (i >> 8) * 7u + seq * 29u) & 0xffu);
}

// A PointCloud2 around caller-owned buffers (fields and data must outlive the message).
struct Cloud {
  sensor_msgs_msg_dds__PointField_ scene_fields[std::size(kScenePointFields)];
  sensor_msgs_msg_dds__PointField_ frame_fields[std::size(kFramePointFields)];
  sensor_msgs_msg_dds__PointCloud2_ m{};
  std::vector<std::uint8_t> data;
  Cloud(bool scene, std::uint32_t points) : data(payload_bytes(scene, points), 0x5a) {
    fill_fields(kScenePointFields, scene_fields);
    fill_fields(kFramePointFields, frame_fields);
    sensor_msgs_msg_dds__PointField_* fields = scene ? scene_fields : frame_fields;
    const auto n_fields = static_cast<std::uint32_t>(scene ? std::size(kScenePointFields)
                                                           : std::size(kFramePointFields));
    m.header.frame_id = const_cast<char*>(kBaseFrameId);
    m.height = 1;
    m.width = points;
    m.fields = {n_fields, n_fields, fields, false};
    m.point_step = scene ? kScenePointStep : kFramePointStep;
    m.row_step = payload_bytes(scene, points);
    m.data = {m.row_step, m.row_step, data.data(), false};
    m.is_dense = true;
  }
  Cloud(const Cloud&) = delete;
  Cloud& operator=(const Cloud&) = delete;
};

double ms_between(TimeNs a, TimeNs b) { return static_cast<double>(b - a) / 1e6; }

// The receiver of a one-way case: takes `samples` samples of case `idx` (or gives up after
// timeout_s) and writes "count p50 p99 max" (ms) to out. echo: writes each sample straight back
// on the echo topic (as ddsperf's pong does), for the round-trip measurement.
int receive(int domain, int idx, bool echo, const std::string& out, double timeout_s) {
  const Case& c = kCases[idx];
  Participant p(static_cast<dds_domainid_t>(domain));
  Topic t(p, &sensor_msgs_msg_dds__PointCloud2__desc, c.topic);
  Reader<sensor_msgs_msg_dds__PointCloud2_> r(p, t, qos_for(c));
  Topic et(p, &sensor_msgs_msg_dds__PointCloud2__desc, echo_topic(c));
  Writer<sensor_msgs_msg_dds__PointCloud2_> back;
  if (echo) back = Writer<sensor_msgs_msg_dds__PointCloud2_>(p, et, qos_for(c));
  WaitSet ws(p);
  ws.attach_data_available(r);
  std::vector<double> ms;
  const TimeNs end = monotonic_ns() + ns_from_seconds(timeout_s);
  while (static_cast<int>(ms.size()) < c.samples && monotonic_ns() < end) {
    ws.wait(DDS_MSECS(100));
    r.take_each([&](const sensor_msgs_msg_dds__PointCloud2_& s, const dds_sample_info_t&) {
      const TimeNs now = realtime_ns();
      if (echo) back.write(s);
      if (s.data._length == payload_bytes(c))
        ms.push_back(static_cast<double>(now - from_ros_time(s.header.stamp)) / 1e6);
    });
  }
  std::ofstream(out) << stats_of(ms) << "\n";
  return ms.empty() ? 1 : 0;
}

// The receiver of frame_with_scenes: frame batches and background scenes in one process, both
// taken through one waitset; writes the frame and the scene statistics (ms) to out.
int receive_with_scenes(int domain, int idx, const std::string& out, double timeout_s) {
  const Case& c = kCases[idx];
  Participant p(static_cast<dds_domainid_t>(domain));
  Topic ft(p, &sensor_msgs_msg_dds__PointCloud2__desc, c.topic);
  Reader<sensor_msgs_msg_dds__PointCloud2_> fr(p, ft, qos_for(false));
  Topic st(p, &sensor_msgs_msg_dds__PointCloud2__desc, kBackgroundSceneTopic);
  Reader<sensor_msgs_msg_dds__PointCloud2_> sr(p, st, qos_for(true));
  WaitSet ws(p);
  ws.attach_data_available(fr);
  ws.attach_data_available(sr);
  std::vector<double> frame_ms, scene_ms;
  const TimeNs end = monotonic_ns() + ns_from_seconds(timeout_s);
  const auto latency = [](const sensor_msgs_msg_dds__PointCloud2_& s) {
    return static_cast<double>(realtime_ns() - from_ros_time(s.header.stamp)) / 1e6;
  };
  while (static_cast<int>(frame_ms.size()) < c.samples && monotonic_ns() < end) {
    ws.wait(DDS_MSECS(100));
    fr.take_each([&](const sensor_msgs_msg_dds__PointCloud2_& s, const dds_sample_info_t&) {
      if (s.data._length == payload_bytes(c)) frame_ms.push_back(latency(s));
    });
    sr.take_each([&](const sensor_msgs_msg_dds__PointCloud2_& s, const dds_sample_info_t&) {
      if (s.data._length == payload_bytes(true, kScenePoints)) scene_ms.push_back(latency(s));
    });
  }
  std::ofstream(out) << stats_of(frame_ms) << stats_of(scene_ms) << "\n";
  return frame_ms.empty() ? 1 : 0;
}

// Waits for the first valid sample of the expected size on r and returns the monotonic time it
// was taken (0 on timeout); *equal says whether its bytes are the expected ones.
TimeNs take_first_scene(const Reader<sensor_msgs_msg_dds__PointCloud2_>& r, const WaitSet& ws,
                        const std::vector<std::uint8_t>& expected, double timeout_s, bool* equal) {
  const TimeNs end = monotonic_ns() + ns_from_seconds(timeout_s);
  TimeNs taken = 0;
  while (taken == 0 && monotonic_ns() < end) {
    ws.wait(DDS_MSECS(20));
    r.take_each([&](const sensor_msgs_msg_dds__PointCloud2_& s, const dds_sample_info_t&) {
      if (taken != 0) return;
      taken = monotonic_ns();
      *equal = s.data._length == expected.size() &&
               std::memcmp(s.data._buffer, expected.data(), expected.size()) == 0;
    });
  }
  return taken;
}

// The receiver of late_join_scene100k, in two rounds of `samples` joins, each after one untimed
// join and 150 ms apart, deleting what it created after each join:
// (a) a headset started mid-scan: creates a participant (with no other participant of the
//     domain in this process, so Cyclone starts the domain afresh: sockets, threads, discovery
//     of the writer's participant, as in a new process), topic, reader and waitset and waits for
//     the scene; timed from creating the participant and from creating the reader;
// (b) a reader created in a participant that exists and has discovered the writer; timed from
//     creating the reader.
// Writes the statistics (ms) of (a) from the participant, (a) from the reader, (b), then the
// number of scenes whose bytes differed from what was written and the joins that timed out.
int receive_late_join(int domain, int idx, const std::string& out) {
  const Case& c = kCases[idx];
  std::vector<std::uint8_t> expected(payload_bytes(c));
  fill_pattern(expected, 1);
  std::vector<double> join_ms, join_reader_ms, reader_ms;
  int differ = 0, timeouts = 0;
  const auto join = [&](const Participant& p, const Topic& t, TimeNs* taken, bool* eq) {
    const TimeNs t1 = monotonic_ns();
    Reader<sensor_msgs_msg_dds__PointCloud2_> r(p, t, qos_for(c));
    WaitSet ws(p);
    ws.attach_data_available(r);
    *taken = take_first_scene(r, ws, expected, 5.0, eq);
    return t1;
  };
  for (int i = -1; i < c.samples; ++i) {  // (a); i = -1: untimed
    std::this_thread::sleep_for(std::chrono::milliseconds(150));
    const TimeNs t0 = monotonic_ns();
    Participant p(static_cast<dds_domainid_t>(domain));
    Topic t(p, &sensor_msgs_msg_dds__PointCloud2__desc, c.topic);
    TimeNs t2 = 0;
    bool eq = false;
    const TimeNs t1 = join(p, t, &t2, &eq);
    if (i < 0) continue;
    if (t2 == 0) {
      ++timeouts;
      continue;
    }
    join_ms.push_back(ms_between(t0, t2));
    join_reader_ms.push_back(ms_between(t1, t2));
    if (!eq) ++differ;
    std::printf("join %d: participant + reader %.3f ms (from the reader %.3f ms)%s\n", i,
                join_ms.back(), join_reader_ms.back(), eq ? "" : " BYTES DIFFER");
  }
  Participant kept(static_cast<dds_domainid_t>(domain));
  Topic kept_topic(kept, &sensor_msgs_msg_dds__PointCloud2__desc, c.topic);
  for (int i = -1; i < c.samples; ++i) {  // (b); i = -1: untimed, discovers the writer
    std::this_thread::sleep_for(std::chrono::milliseconds(150));
    TimeNs t2 = 0;
    bool eq = false;
    const TimeNs t1 = join(kept, kept_topic, &t2, &eq);
    if (i < 0) continue;
    if (t2 == 0) {
      ++timeouts;
      continue;
    }
    reader_ms.push_back(ms_between(t1, t2));
    if (!eq) ++differ;
    std::printf("join %d: reader %.3f ms%s\n", i, reader_ms.back(), eq ? "" : " BYTES DIFFER");
  }
  std::ofstream(out) << stats_of(join_ms) << stats_of(join_reader_ms) << stats_of(reader_ms)
                     << differ << " " << timeouts << "\n";
  return join_ms.empty() || reader_ms.empty() ? 1 : 0;
}

pid_t spawn(const std::vector<std::string>& argv, const std::string& log) {
  const pid_t pid = fork();
  if (pid == 0) {
    if (FILE* f = std::freopen(log.c_str(), "w", stdout)) (void)f;
    dup2(1, 2);
    std::vector<char*> a;
    for (const auto& s : argv) a.push_back(const_cast<char*>(s.c_str()));
    a.push_back(nullptr);
    execvp(a[0], a.data());
    _exit(127);
  }
  return pid;
}

int wait_exit(pid_t pid) {
  int st = 0;
  waitpid(pid, &st, 0);
  return WIFEXITED(st) ? WEXITSTATUS(st) : -1;
}

std::vector<std::string> receiver_argv(const std::string& self, int idx, int domain,
                                       const std::string& res) {
  return {self,       "--receive", std::to_string(idx), "--domain", std::to_string(domain),
          "--result", res};
}

// Waits until w has matched `readers` readers (or 20 s), then lets discovery settle.
void wait_matched(const Writer<sensor_msgs_msg_dds__PointCloud2_>& w, std::uint32_t readers) {
  const TimeNs match_end = monotonic_ns() + ns_from_seconds(20);
  while (w.matched() < readers && monotonic_ns() < match_end)
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
}

struct OneWayResult {
  Stats latency;
  Stats write_ms;  // the sender's dds_write calls (ms), scenes only
};

// echo: the round trip through an echoing receiver, halved (the sender's own clock), measured
// the way ddsperf measures its anchor; otherwise the one-way publish-to-receive latency.
OneWayResult run_ours(const std::string& self, int domain, int idx, bool echo,
                      const std::string& tmp) {
  const Case& c = kCases[idx];
  const std::string tag = std::string(c.name) + (echo ? "_echo" : "");
  const std::string res = tmp + "/ours_" + tag + ".txt";
  std::vector<std::string> argv = receiver_argv(self, idx, domain, res);
  if (echo) argv.push_back("--echo");
  const pid_t rx = spawn(argv, tmp + "/receiver_" + tag + ".log");
  OneWayResult out;
  std::vector<double> rtt_half_ms, write_ms;
  {
    Participant p(static_cast<dds_domainid_t>(domain));
    Topic t(p, &sensor_msgs_msg_dds__PointCloud2__desc, c.topic);
    Writer<sensor_msgs_msg_dds__PointCloud2_> w(p, t, qos_for(c));
    Topic et(p, &sensor_msgs_msg_dds__PointCloud2__desc, echo_topic(c));
    Reader<sensor_msgs_msg_dds__PointCloud2_> er;
    WaitSet ews(p);
    if (echo) {
      er = Reader<sensor_msgs_msg_dds__PointCloud2_>(p, et, qos_for(c));
      ews.attach_data_available(er);
    }
    const TimeNs match_end = monotonic_ns() + ns_from_seconds(20);
    while ((w.matched() == 0 || (echo && er.matched() == 0)) && monotonic_ns() < match_end)
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
    std::this_thread::sleep_for(std::chrono::milliseconds(300));  // discovery settles
    Cloud cloud(c.scene, c.points);
    const TimeNs period = ns_from_seconds(1.0 / c.rate_hz);
    TimeNs next = monotonic_ns();
    for (int i = 0; i < c.samples; ++i) {
      const TimeNs now = monotonic_ns();
      if (next > now) std::this_thread::sleep_for(std::chrono::nanoseconds(next - now));
      next += period;
      const TimeNs sent = realtime_ns();
      set_ros_time(sent, &cloud.m.header.stamp);
      const TimeNs w0 = monotonic_ns();
      w.write(cloud.m);
      if (c.scene) write_ms.push_back(ms_between(w0, monotonic_ns()));
      if (!echo) continue;
      const TimeNs give_up = monotonic_ns() + ns_from_seconds(0.5);
      bool back = false;
      while (!back && monotonic_ns() < give_up) {
        ews.wait(DDS_MSECS(50));
        er.take_each([&](const sensor_msgs_msg_dds__PointCloud2_& e, const dds_sample_info_t&) {
          if (from_ros_time(e.header.stamp) != sent) return;  // a late echo of an earlier one
          rtt_half_ms.push_back(static_cast<double>(realtime_ns() - sent) / 2e6);
          back = true;
        });
      }
    }
    if (wait_exit(rx) == 0 && !echo) std::ifstream(res) >> out.latency;
  }
  if (echo) out.latency = stats_of(rtt_half_ms);
  out.write_ms = stats_of(write_ms);
  return out;
}

struct LateJoinResult {
  Stats join, join_reader, reader;
  int differ = -1, timeouts = -1;
};

LateJoinResult run_late_join(const std::string& self, int domain, int idx, const std::string& tmp) {
  const Case& c = kCases[idx];
  const std::string res = tmp + "/ours_" + c.name + ".txt";
  LateJoinResult out;
  Participant p(static_cast<dds_domainid_t>(domain));
  Topic t(p, &sensor_msgs_msg_dds__PointCloud2__desc, c.topic);
  Writer<sensor_msgs_msg_dds__PointCloud2_> w(p, t, qos_for(c));
  Cloud cloud(true, c.points);
  fill_pattern(cloud.data, 1);
  set_ros_time(realtime_ns(), &cloud.m.header.stamp);
  w.write(cloud.m);  // the scene of the scan so far, before any reader exists
  const pid_t rx = spawn(receiver_argv(self, idx, domain, res),
                         tmp + "/receiver_" + std::string(c.name) + ".log");
  if (wait_exit(rx) == 0)
    std::ifstream(res) >> out.join >> out.join_reader >> out.reader >> out.differ >> out.timeouts;
  return out;
}

struct WithScenesResult {
  Stats frame, scene, scene_write_ms;
};

WithScenesResult run_with_scenes(const std::string& self, int domain, int idx,
                                 const std::string& tmp) {
  const Case& c = kCases[idx];
  const std::string res = tmp + "/ours_" + c.name + ".txt";
  const pid_t rx = spawn(receiver_argv(self, idx, domain, res),
                         tmp + "/receiver_" + std::string(c.name) + ".log");
  WithScenesResult out;
  std::vector<double> scene_write_ms;
  {
    Participant p(static_cast<dds_domainid_t>(domain));
    Topic ft(p, &sensor_msgs_msg_dds__PointCloud2__desc, c.topic);
    Writer<sensor_msgs_msg_dds__PointCloud2_> fw(p, ft, qos_for(false));
    Topic st(p, &sensor_msgs_msg_dds__PointCloud2__desc, kBackgroundSceneTopic);
    Writer<sensor_msgs_msg_dds__PointCloud2_> sw(p, st, qos_for(true));
    wait_matched(fw, 1);
    wait_matched(sw, 1);
    std::atomic<bool> stop{false};
    std::thread scenes([&] {
      Cloud scene(true, kScenePoints);
      const TimeNs period = ns_from_seconds(1.0 / kBackgroundSceneHz);
      TimeNs next = monotonic_ns() + period / 3;  // not in step with the frames
      while (!stop.load()) {
        const TimeNs now = monotonic_ns();
        if (next > now) {
          std::this_thread::sleep_for(std::chrono::nanoseconds(std::min(next - now, period)));
          continue;
        }
        next += period;
        set_ros_time(realtime_ns(), &scene.m.header.stamp);
        const TimeNs w0 = monotonic_ns();
        sw.write(scene.m);
        scene_write_ms.push_back(ms_between(w0, monotonic_ns()));
      }
    });
    Cloud frame(false, c.points);
    const TimeNs period = ns_from_seconds(1.0 / c.rate_hz);
    TimeNs next = monotonic_ns();
    for (int i = 0; i < c.samples; ++i) {
      const TimeNs now = monotonic_ns();
      if (next > now) std::this_thread::sleep_for(std::chrono::nanoseconds(next - now));
      next += period;
      set_ros_time(realtime_ns(), &frame.m.header.stamp);
      fw.write(frame.m);
    }
    if (wait_exit(rx) == 0) std::ifstream(res) >> out.frame >> out.scene;
    stop = true;
    scenes.join();
  }
  out.scene_write_ms = stats_of(scene_write_ms);
  return out;
}

// ddsperf ping/pong at payload size `bytes` and `rate_hz`, triggered by mode ("listener" or
// "waitset"), for `seconds`. Its per-second lines give percentiles of round trip / 2 already:
// ddsperf halves each round trip before it records it (update_roundtrip in ddsperf.c is passed
// (tnow - source_timestamp) / 2), so the figures are used as printed, not halved again. We take
// the median over the seconds of the per-second 50% and 99% values, and the largest max.
// bg_bytes > 0: the pong process also subscribes ("sub", same triggering) to a third ddsperf
// process publishing samples of bg_bytes at bg_hz, as our receiver takes scenes alongside.
Stats run_ddsperf(int domain, std::uint32_t bytes, double rate_hz, double seconds,
                  const std::string& tag, const char* mode, const std::string& tmp,
                  std::uint32_t bg_bytes = 0, double bg_hz = 0) {
  const std::string dom = std::to_string(domain);
  const std::string d = std::to_string(static_cast<int>(seconds) + 2);
  std::vector<std::string> pong_argv = {
      "ddsperf", "-i", dom, "-D", std::to_string(static_cast<int>(seconds) + 4), "pong", mode};
  if (bg_bytes > 0) {
    pong_argv.push_back("sub");
    pong_argv.push_back(mode);
  }
  const pid_t pong = spawn(pong_argv, tmp + "/ddsperf_pong_" + tag + "_" + mode + ".log");
  pid_t pub = -1;
  if (bg_bytes > 0) {
    char bg_rate[32];
    std::snprintf(bg_rate, sizeof bg_rate, "%gHz", bg_hz);
    pub = spawn({"ddsperf", "-i", dom, "-D", std::to_string(static_cast<int>(seconds) + 3), "pub",
                 bg_rate, "size", std::to_string(bg_bytes)},
                tmp + "/ddsperf_pub_" + tag + "_" + mode + ".log");
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(500));
  char rate[32];
  std::snprintf(rate, sizeof rate, "%gHz", rate_hz);
  const std::string log = tmp + "/ddsperf_ping_" + tag + "_" + mode + ".log";
  const pid_t ping = spawn(
      {"ddsperf", "-i", dom, "-D", d, "ping", rate, "size", std::to_string(bytes), mode}, log);
  wait_exit(ping);
  kill(pong, SIGTERM);
  wait_exit(pong);
  if (pub > 0) {
    kill(pub, SIGTERM);
    wait_exit(pub);
  }
  std::ifstream f(log);
  std::string line;
  std::vector<double> p50, p99, mx;
  int count = 0;
  const std::regex re("50% ([0-9.]+)us 90% [0-9.]+us 99% ([0-9.]+)us max ([0-9.]+)us cnt ([0-9]+)");
  while (std::getline(f, line)) {
    std::smatch m;
    if (!std::regex_search(line, m, re)) continue;
    p50.push_back(std::stod(m[1]) / 1e3);
    p99.push_back(std::stod(m[2]) / 1e3);
    mx.push_back(std::stod(m[3]) / 1e3);
    count += std::stoi(m[4]);
  }
  Stats s;
  s.count = count;
  s.p50 = percentile(p50, 0.5);
  s.p99 = percentile(p99, 0.5);
  s.max = mx.empty() ? 0 : *std::max_element(mx.begin(), mx.end());
  return s;
}

Stats run_ddsperf(int domain, const Case& c, const char* mode, const std::string& tmp) {
  const double seconds = std::max(4.0, c.samples / c.rate_hz);
  if (c.kind == Kind::kFrameWithScenes)
    return run_ddsperf(domain, payload_bytes(c), c.rate_hz, seconds, c.name, mode, tmp,
                       payload_bytes(true, kScenePoints), kBackgroundSceneHz);
  // late joins: the anchor is the steady one-way time of the same sample size, 6 s of it
  return run_ddsperf(domain, payload_bytes(c), c.rate_hz, c.kind == Kind::kLateJoin ? 6.0 : seconds,
                     c.name, mode, tmp);
}

struct Anchors {
  Stats listener, waitset;
};

std::string profile_name() {
  const char* uri = std::getenv("CYCLONEDDS_URI");
  return uri ? uri : "";
}

// One comparison per statistic (p50, p99) of o, with the ddsperf anchors of a.
void emit(const std::string& out_dir, const std::string& stem, const Case& c, const Stats& o,
          const Anchors& a, const std::string& how,
          const std::vector<std::pair<std::string, std::string>>& extra, bool frame_target,
          double absolute_p50_target = 0, const char* absolute_text = nullptr) {
  if (o.count == 0 || out_dir.empty()) return;
  for (const auto& [stat, value, anchor_value, ws_value] :
       {std::tuple{"p50", o.p50, a.listener.p50, a.waitset.p50},
        std::tuple{"p99", o.p99, a.listener.p99, a.waitset.p99}}) {
    Comparison cmp = make_comparison(stem + "_" + stat, "ms", "lower", value);
    if (a.listener.count > 0) cmp.anchors.push_back({"ddsperf_rtt_half", anchor_value});
    if (a.waitset.count > 0) cmp.anchors.push_back({"ddsperf_waitset_rtt_half", ws_value});
    cmp.description = std::string(stat) + " " + how +
                      "; loopback, production QoS, taken through "
                      "a waitset; anchors: ddsperf ping/pong round trip / 2 of " +
                      std::to_string(payload_bytes(c)) +
                      " B samples, same profile, listener (its default) and waitset triggering";
    if (frame_target)
      cmp.targets.push_back(
          {"per-frame batches within 2x of ddsperf at the same size "
           "(same waitset delivery)",
           "ddsperf_waitset_rtt_half", 0.5});
    if (absolute_text && std::string(stat) == "p50")
      cmp.targets.push_back({absolute_text, "", absolute_p50_target});
    cmp.details = {{"samples", std::to_string(o.count)},
                   {"payload_bytes", std::to_string(payload_bytes(c))},
                   {"max_ms", json_number(o.max)},
                   {"ddsperf_roundtrips", std::to_string(a.listener.count)},
                   {"ddsperf_max_ms", json_number(a.listener.max)},
                   {"ddsperf_waitset_roundtrips", std::to_string(a.waitset.count)},
                   {"ddsperf_waitset_max_ms", json_number(a.waitset.max)},
                   {"cyclonedds_uri", json_string(profile_name())}};
    cmp.details.insert(cmp.details.end(), extra.begin(), extra.end());
    write_comparison(out_dir, cmp);
  }
}

// The sender's dds_write of one scene (ms): no anchor (ddsperf does not time its writes).
void emit_write(const std::string& out_dir, const std::string& stem, const Stats& w,
                const std::string& how) {
  if (w.count == 0 || out_dir.empty()) return;
  for (const auto& [stat, value] : {std::pair{"p50", w.p50}, std::pair{"p99", w.p99}}) {
    Comparison cmp = make_comparison(stem + "_" + stat, "ms", "lower", value);
    cmp.description = std::string(stat) + " time of one dds_write of a " +
                      std::to_string(payload_bytes(true, kScenePoints)) +
                      " B scene on the writer's thread (" + how +
                      "): how long the per-frame batches queue behind a scene on a publisher "
                      "thread that writes both; no anchor";
    cmp.details = {{"writes", std::to_string(w.count)},
                   {"max_ms", json_number(w.max)},
                   {"cyclonedds_uri", json_string(profile_name())}};
    write_comparison(out_dir, cmp);
  }
}

}  // namespace

int main(int argc, char** argv) {
  cli::App app{
      "echosight_bench_dds: publish-to-receive latency over DDS on loopback for per-frame batches "
      "and 10k / 100k\n"
      "point scenes, a late-joining reader of a 100k scene, per-frame batches while scenes flow, "
      "against Cyclone's\n"
      "ddsperf ping/pong at the same sizes. Writes DIR/dds_*.json.\n"
      "Uses CYCLONEDDS_URI if set, else the repo's pipeline/dds/profiles/loopback.xml."};
  std::string out_dir, result;
  int domain = 40, receive_idx = -1;
  bool echo = false;
  std::vector<std::string> only;
  std::vector<std::string> names;
  for (const Case& c : kCases) names.push_back(c.name);
  app.add_option("--case", only,
                 "run only these cases (frame, scene10k, scene100k, late_join_scene100k, "
                 "frame_with_scenes); default all")
      ->check(cli::IsMember(names));
  app.add_option("--out", out_dir, "write DIR/dds_*.json (created if missing)");
  app.add_option("--domain", domain, "DDS domain for the bench (ddsperf uses domain+1)")
      ->capture_default_str();
  app.add_option("--receive", receive_idx, "internal: run as the receiver of case N");
  app.add_flag("--echo", echo, "internal: the receiver writes every sample back");
  app.add_option("--result", result, "internal: the receiver's result file");
  ECHOSIGHT_CLI_PARSE(app, argc, argv);
  if (!std::getenv("CYCLONEDDS_URI")) setenv("CYCLONEDDS_URI", "file://" ECHOSIGHT_DDS_PROFILE, 1);
  if (receive_idx >= 0) {
    if (receive_idx >= static_cast<int>(std::size(kCases))) return 2;
    switch (kCases[receive_idx].kind) {
      case Kind::kLateJoin:
        return receive_late_join(domain, receive_idx, result);
      case Kind::kFrameWithScenes:
        return receive_with_scenes(domain, receive_idx, result, 60.0);
      case Kind::kOneWay:
        break;
    }
    return receive(domain, receive_idx, echo, result, 60.0);
  }

  char self[4096];
  const ssize_t n = readlink("/proc/self/exe", self, sizeof self - 1);
  if (n <= 0) return 1;
  self[n] = 0;
  const std::string tmp = out_dir.empty() ? std::string("/tmp") : out_dir;
  if (!out_dir.empty()) std::filesystem::create_directories(out_dir);
  const bool have_ddsperf = std::system("command -v ddsperf > /dev/null") == 0;
  std::fprintf(stderr, "echosight_bench_dds: CYCLONEDDS_URI=%s\n", profile_name().c_str());
  int rc = 0;
  for (int i = 0; i < static_cast<int>(std::size(kCases)); ++i) {
    const Case& c = kCases[i];
    if (!only.empty() && std::find(only.begin(), only.end(), c.name) == only.end()) continue;
    const auto anchors = [&] {
      Anchors a;
      if (!have_ddsperf) return a;
      a.listener = run_ddsperf(domain + 1, c, "listener", tmp);
      a.waitset = run_ddsperf(domain + 1, c, "waitset", tmp);
      return a;
    };
    if (c.kind == Kind::kLateJoin) {
      const LateJoinResult ours = run_late_join(self, domain, i, tmp);
      const Anchors a = anchors();
      std::fprintf(stderr,
                   "echosight_bench_dds: %s (%u B): new participant + reader n=%d p50 %.3f ms "
                   "p99 %.3f ms max %.3f ms (from the reader: p50 %.3f ms) | new reader n=%d "
                   "p50 %.3f ms p99 %.3f ms max %.3f ms | bytes differ %d, timeouts %d | ddsperf "
                   "rtt/2 listener p50 %.3f ms, waitset p50 %.3f ms p99 %.3f ms\n",
                   c.name, payload_bytes(c), ours.join.count, ours.join.p50, ours.join.p99,
                   ours.join.max, ours.join_reader.p50, ours.reader.count, ours.reader.p50,
                   ours.reader.p99, ours.reader.max, ours.differ, ours.timeouts, a.listener.p50,
                   a.waitset.p50, a.waitset.p99);
      if (ours.join.count == 0 || ours.reader.count == 0 || ours.differ != 0) rc = 1;
      const std::vector<std::pair<std::string, std::string>> extra = {
          {"joins_timed_out", std::to_string(ours.timeouts)},
          {"scenes_with_wrong_bytes", std::to_string(ours.differ)}};
      auto join_extra = extra;
      join_extra.push_back({"from_reader_creation_p50_ms", json_number(ours.join_reader.p50)});
      join_extra.push_back({"from_reader_creation_p99_ms", json_number(ours.join_reader.p99)});
      emit(out_dir, "dds_late_join_scene100k", c, ours.join, a,
           "time a headset that starts mid-scan waits for the current 100k-point scene: from "
           "creating its participant to the transient-local scene taken (participant and "
           "reader created afresh each time, the writer idle with one scene written)",
           join_extra, false, 10.0, "a late joiner has the whole 100k scene within 10 ms (p50)");
      emit(out_dir, "dds_late_reader_scene100k", c, ours.reader, a,
           "time from creating a reader in a participant that already exists to the "
           "transient-local 100k-point scene taken (the writer idle with one scene written)",
           extra, false, 10.0, "a late joiner has the whole 100k scene within 10 ms (p50)");
      continue;
    }
    if (c.kind == Kind::kFrameWithScenes) {
      const WithScenesResult ours = run_with_scenes(self, domain, i, tmp);
      const Anchors a = anchors();
      std::fprintf(stderr,
                   "echosight_bench_dds: %s (%u B at %g Hz, 100k scenes at %g Hz): frames n=%d "
                   "p50 %.3f ms p99 %.3f ms max %.3f ms | scenes n=%d p50 %.3f ms p99 %.3f ms | "
                   "scene dds_write p50 %.3f ms max %.3f ms | ddsperf rtt/2 with 2.8 MB pub "
                   "listener p50 %.3f ms p99 %.3f ms, waitset p50 %.3f ms p99 %.3f ms\n",
                   c.name, payload_bytes(c), c.rate_hz, kBackgroundSceneHz, ours.frame.count,
                   ours.frame.p50, ours.frame.p99, ours.frame.max, ours.scene.count, ours.scene.p50,
                   ours.scene.p99, ours.scene_write_ms.p50, ours.scene_write_ms.max, a.listener.p50,
                   a.listener.p99, a.waitset.p50, a.waitset.p99);
      if (ours.frame.count == 0) rc = 1;
      emit(out_dir, "dds_latency_frame_with_scenes", c, ours.frame, a,
           "publish-to-receive latency (one way, stamp to take) of per-frame batches at 60 Hz "
           "while 100k-point scenes (2.8 MB) flow at 2 Hz from another thread of the same "
           "participant to the same receiver process; the anchors' pong process likewise takes "
           "2.8 MB samples at 2 Hz from a ddsperf publisher",
           {{"scenes_received", std::to_string(ours.scene.count)},
            {"scene_p50_ms", json_number(ours.scene.p50)},
            {"scene_p99_ms", json_number(ours.scene.p99)},
            {"scene_max_ms", json_number(ours.scene.max)},
            {"scene_write_p50_ms", json_number(ours.scene_write_ms.p50)},
            {"scene_write_max_ms", json_number(ours.scene_write_ms.max)}},
           true);
      continue;
    }
    const OneWayResult ours = run_ours(self, domain, i, false, tmp);
    // The round trip only for the per-frame batch, the size the target is about.
    const OneWayResult ours_rtt = c.scene ? OneWayResult{} : run_ours(self, domain, i, true, tmp);
    const Anchors a = anchors();
    std::fprintf(stderr,
                 "echosight_bench_dds: %s (%u B): ours one-way n=%d p50 %.3f ms p99 %.3f ms max "
                 "%.3f ms | ours rtt/2 n=%d p50 %.3f ms p99 %.3f ms | ddsperf rtt/2 listener n=%d "
                 "p50 %.3f ms p99 %.3f ms | ddsperf rtt/2 waitset n=%d p50 %.3f ms p99 %.3f ms\n",
                 c.name, payload_bytes(c), ours.latency.count, ours.latency.p50, ours.latency.p99,
                 ours.latency.max, ours_rtt.latency.count, ours_rtt.latency.p50,
                 ours_rtt.latency.p99, a.listener.count, a.listener.p50, a.listener.p99,
                 a.waitset.count, a.waitset.p50, a.waitset.p99);
    if (c.scene)
      std::fprintf(stderr,
                   "echosight_bench_dds: %s: the sender's dds_write n=%d p50 %.3f ms p99 %.3f ms "
                   "max %.3f ms\n",
                   c.name, ours.write_ms.count, ours.write_ms.p50, ours.write_ms.p99,
                   ours.write_ms.max);
    if (ours.latency.count == 0 || (!c.scene && ours_rtt.latency.count == 0)) rc = 1;
    char rate[32];
    std::snprintf(rate, sizeof rate, "%g", c.rate_hz);
    const std::string what = std::string(c.scene ? "scene snapshot" : "per-frame batch") + " of " +
                             std::to_string(c.points) + " points (" +
                             std::to_string(payload_bytes(c)) + " B) at " + rate + " Hz";
    std::vector<std::pair<std::string, std::string>> extra = {{"rate_hz", json_number(c.rate_hz)}};
    if (c.scene) {
      extra.push_back({"sender_write_p50_ms", json_number(ours.write_ms.p50)});
      extra.push_back({"sender_write_max_ms", json_number(ours.write_ms.max)});
    }
    emit(out_dir, std::string("dds_latency_") + c.name, c, ours.latency, a,
         "publish-to-receive latency (one way, stamp to take), " + what, extra, !c.scene);
    emit(out_dir, std::string("dds_rtt_half_") + c.name, c, ours_rtt.latency, a,
         "round trip / 2 through an echoing receiver (measured as ddsperf measures), " + what,
         extra, !c.scene);
    if (c.points == kScenePoints)
      emit_write(out_dir, "dds_write_scene100k", ours.write_ms,
                 "4 Hz, one reader matched in another process");
  }
  return rc;
}
