// echosight_bench_dds: publish-to-receive latency over DDS on loopback, for the three sample
// sizes the glasses get: a per-frame batch (PointCloud2, 256 points x 16 B), and scene snapshots
// of 10k and 100k voxels (24 B each), each on its production topic QoS (dds/topics.h). The
// sender stamps header.stamp with the wall clock just before dds_write; a separate receiver
// process (this binary with --receive) takes the sample and records receive - stamp (one host,
// one clock): dds_latency_*.json.
//
// Anchor, run in the same bench for the same payload sizes and rates: Cyclone's own ddsperf
// ping/pong (KS topic, sequence of octets of the same size), whose round-trip time / 2 it
// reports as one-way latency; once with its default listener triggering (the sample handled on
// Cyclone's receive thread) and once with waitset triggering, which is how our receiver and
// echosight-headset take samples. A round trip is not the same measurement as a stamp-to-take
// one-way time (the echo leg reaches a process that was busy a moment ago), so the per-frame
// batch is also measured as ddsperf measures: sent to a receiver that writes it straight back,
// round trip / 2 on the sender's clock (dds_rtt_half_frame_*.json). Target (issue #5):
// per-frame batches within 2x of ddsperf at the same size, against the waitset run; both the
// one-way and the round-trip rows carry it, docs/benchmarks.md says which is like for like.
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <array>
#include <chrono>
#include <cstdio>
#include <fstream>
#include <regex>
#include <sstream>
#include <thread>
#include <vector>

#include "bench/bench_common.h"
#include "pipeline/dds/point_layout.h"
#include "pipeline/dds/topics.h"
#include "pipeline/dds/wall_clock.h"

using namespace echosight;
using namespace echosight::dds;
using namespace echosight::bench;

namespace {

struct Case {
  const char* name;  // comparison stem
  const char* topic;
  bool scene;
  std::uint32_t points;
  double rate_hz;
  int samples;
};
constexpr Case kCases[] = {
    {"frame", "rt/bench/frame_points", false, 256, 60.0, 600},
    {"scene10k", "rt/bench/scene10k", true, 10'000, 10.0, 100},
    {"scene100k", "rt/bench/scene100k", true, 100'000, 4.0, 40},
};

std::uint32_t payload_bytes(const Case& c) {
  return c.points * (c.scene ? kScenePointStep : kFramePointStep);
}

Qos qos_for(const Case& c) { return c.scene ? scene_qos() : frame_points_qos(64); }

double percentile(std::vector<double> v, double q) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  const std::size_t k =
      std::min(v.size() - 1, static_cast<std::size_t>(q * static_cast<double>(v.size())));
  return v[k];
}

std::string echo_topic(const Case& c) { return std::string(c.topic) + "_echo"; }

// The receiver: takes `samples` samples of case `idx` (or gives up after timeout_s) and writes
// "count p50 p99 max" (ms) to out. echo: writes each sample straight back on the echo topic
// (as ddsperf's pong does), for the round-trip measurement.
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
  std::ofstream(out) << ms.size() << " " << percentile(ms, 0.5) << " " << percentile(ms, 0.99)
                     << " " << (ms.empty() ? 0 : *std::max_element(ms.begin(), ms.end())) << "\n";
  return ms.empty() ? 1 : 0;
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

struct Stats {
  int count = 0;
  double p50 = 0, p99 = 0, max = 0;
};

// echo: the round trip through an echoing receiver, halved (the sender's own clock), measured
// the way ddsperf measures its anchor; otherwise the one-way publish-to-receive latency.
Stats run_ours(const std::string& self, int domain, int idx, bool echo, const std::string& tmp) {
  const Case& c = kCases[idx];
  const std::string tag = std::string(c.name) + (echo ? "_echo" : "");
  const std::string res = tmp + "/ours_" + tag + ".txt";
  std::vector<std::string> argv = {
      self, "--receive", std::to_string(idx), "--domain", std::to_string(domain), "--result", res};
  if (echo) argv.push_back("--echo");
  const pid_t rx = spawn(argv, tmp + "/receiver_" + tag + ".log");
  Stats s;
  std::vector<double> rtt_half_ms;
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
    sensor_msgs_msg_dds__PointField_ scene_fields[std::size(kScenePointFields)];
    sensor_msgs_msg_dds__PointField_ frame_fields[std::size(kFramePointFields)];
    sensor_msgs_msg_dds__PointCloud2_ m{};
    std::vector<std::uint8_t> data(payload_bytes(c), 0x5a);
    fill_fields(kScenePointFields, scene_fields);
    fill_fields(kFramePointFields, frame_fields);
    sensor_msgs_msg_dds__PointField_* fields = c.scene ? scene_fields : frame_fields;
    const auto n_fields = static_cast<std::uint32_t>(c.scene ? std::size(kScenePointFields)
                                                             : std::size(kFramePointFields));
    m.header.frame_id = const_cast<char*>(kBaseFrameId);
    m.height = 1;
    m.width = c.points;
    m.fields = {n_fields, n_fields, fields, false};
    m.point_step = c.scene ? kScenePointStep : kFramePointStep;
    m.row_step = payload_bytes(c);
    m.data = {payload_bytes(c), payload_bytes(c), data.data(), false};
    m.is_dense = true;
    const TimeNs period = ns_from_seconds(1.0 / c.rate_hz);
    TimeNs next = monotonic_ns();
    for (int i = 0; i < c.samples; ++i) {
      const TimeNs now = monotonic_ns();
      if (next > now) std::this_thread::sleep_for(std::chrono::nanoseconds(next - now));
      next += period;
      const TimeNs sent = realtime_ns();
      set_ros_time(sent, &m.header.stamp);
      w.write(m);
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
    if (wait_exit(rx) == 0 && !echo) {
      std::ifstream f(res);
      f >> s.count >> s.p50 >> s.p99 >> s.max;
    }
  }
  if (echo && !rtt_half_ms.empty()) {
    s.count = static_cast<int>(rtt_half_ms.size());
    s.p50 = percentile(rtt_half_ms, 0.5);
    s.p99 = percentile(rtt_half_ms, 0.99);
    s.max = *std::max_element(rtt_half_ms.begin(), rtt_half_ms.end());
  }
  return s;
}

// ddsperf ping/pong at the same payload size and rate, triggered by mode ("listener" or
// "waitset"). Its per-second lines give percentiles of round trip / 2 already: ddsperf halves
// each round trip before it records it (update_roundtrip in ddsperf.c is passed
// (tnow - source_timestamp) / 2), so the figures are used as printed, not halved again. We take
// the median over the seconds of the per-second 50% and 99% values, and the largest max.
Stats run_ddsperf(int domain, const Case& c, const char* mode, const std::string& tmp) {
  const double seconds = std::max(4.0, c.samples / c.rate_hz);
  const std::string d = std::to_string(static_cast<int>(seconds) + 2);
  const pid_t pong = spawn({"ddsperf", "-i", std::to_string(domain), "-D",
                            std::to_string(static_cast<int>(seconds) + 4), "pong", mode},
                           tmp + "/ddsperf_pong_" + c.name + "_" + mode + ".log");
  std::this_thread::sleep_for(std::chrono::milliseconds(500));
  char rate[32];
  std::snprintf(rate, sizeof rate, "%gHz", c.rate_hz);
  const std::string log = tmp + "/ddsperf_ping_" + c.name + "_" + mode + ".log";
  const pid_t ping = spawn({"ddsperf", "-i", std::to_string(domain), "-D", d, "ping", rate, "size",
                            std::to_string(payload_bytes(c)), mode},
                           log);
  wait_exit(ping);
  kill(pong, SIGTERM);
  wait_exit(pong);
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

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{
      "echosight_bench_dds: publish-to-receive latency over DDS on loopback for per-frame batches "
      "and 10k / 100k\n"
      "point scenes, against Cyclone's ddsperf ping/pong at the same sizes. Writes "
      "DIR/dds_latency_*.json.\n"
      "Uses CYCLONEDDS_URI if set, else the repo's pipeline/dds/profiles/loopback.xml."};
  std::string out_dir, result;
  int domain = 40, receive_idx = -1;
  bool echo = false;
  std::vector<std::string> only;
  app.add_option("--case", only, "run only these cases (frame, scene10k, scene100k); default all")
      ->check(CLI::IsMember({"frame", "scene10k", "scene100k"}));
  app.add_option("--out", out_dir, "write DIR/dds_latency_*.json (created if missing)");
  app.add_option("--domain", domain, "DDS domain for the bench (ddsperf uses domain+1)")
      ->capture_default_str();
  app.add_option("--receive", receive_idx, "internal: run as the receiver of case N");
  app.add_flag("--echo", echo, "internal: the receiver writes every sample back");
  app.add_option("--result", result, "internal: the receiver's result file");
  CLI11_PARSE(app, argc, argv);
  if (!std::getenv("CYCLONEDDS_URI")) setenv("CYCLONEDDS_URI", "file://" ECHOSIGHT_DDS_PROFILE, 1);
  if (receive_idx >= 0) return receive(domain, receive_idx, echo, result, 60.0);

  char self[4096];
  const ssize_t n = readlink("/proc/self/exe", self, sizeof self - 1);
  if (n <= 0) return 1;
  self[n] = 0;
  const std::string tmp = out_dir.empty() ? std::string("/tmp") : out_dir;
  if (!out_dir.empty()) std::filesystem::create_directories(out_dir);
  const bool have_ddsperf = std::system("command -v ddsperf > /dev/null") == 0;
  int rc = 0;
  for (int i = 0; i < static_cast<int>(std::size(kCases)); ++i) {
    const Case& c = kCases[i];
    if (!only.empty() && std::find(only.begin(), only.end(), c.name) == only.end()) continue;
    const Stats ours = run_ours(self, domain, i, false, tmp);
    // The round trip only for the per-frame batch, the size the target is about.
    const Stats ours_rtt = c.scene ? Stats{} : run_ours(self, domain, i, true, tmp);
    const Stats anchor = have_ddsperf ? run_ddsperf(domain + 1, c, "listener", tmp) : Stats{};
    const Stats ws = have_ddsperf ? run_ddsperf(domain + 1, c, "waitset", tmp) : Stats{};
    std::fprintf(stderr,
                 "echosight_bench_dds: %s (%u B): ours one-way n=%d p50 %.3f ms p99 %.3f ms max "
                 "%.3f ms | ours rtt/2 n=%d p50 %.3f ms p99 %.3f ms | ddsperf rtt/2 listener n=%d "
                 "p50 %.3f ms p99 %.3f ms | ddsperf rtt/2 waitset n=%d p50 %.3f ms p99 %.3f ms\n",
                 c.name, payload_bytes(c), ours.count, ours.p50, ours.p99, ours.max, ours_rtt.count,
                 ours_rtt.p50, ours_rtt.p99, anchor.count, anchor.p50, anchor.p99, ws.count, ws.p50,
                 ws.p99);
    if (ours.count == 0 || (!c.scene && ours_rtt.count == 0)) rc = 1;
    const auto emit = [&](const std::string& stem, const Stats& o, const char* how) {
      if (o.count == 0) return;
      for (const auto& [stat, value, anchor_value, ws_value] :
           {std::tuple{"p50", o.p50, anchor.p50, ws.p50},
            std::tuple{"p99", o.p99, anchor.p99, ws.p99}}) {
        Comparison cmp = make_comparison(stem + c.name + "_" + stat, "ms", "lower", value);
        if (anchor.count > 0) cmp.anchors.push_back({"ddsperf_rtt_half", anchor_value});
        if (ws.count > 0) cmp.anchors.push_back({"ddsperf_waitset_rtt_half", ws_value});
        cmp.description = std::string(stat) + " " + how + ", " +
                          (c.scene ? "scene snapshot" : "per-frame batch") + " of " +
                          std::to_string(c.points) + " points (" +
                          std::to_string(payload_bytes(c)) +
                          " B), loopback, production QoS, taken through a waitset; anchors: "
                          "ddsperf ping/pong round trip / 2, same size and rate, listener (its "
                          "default) and waitset triggering";
        if (!c.scene)
          cmp.targets.push_back(
              {"per-frame batches within 2x of ddsperf at the same size "
               "(same waitset delivery)",
               "ddsperf_waitset_rtt_half", 0.5});
        cmp.details = {{"samples", std::to_string(o.count)},
                       {"rate_hz", json_number(c.rate_hz)},
                       {"payload_bytes", std::to_string(payload_bytes(c))},
                       {"max_ms", json_number(o.max)},
                       {"ddsperf_roundtrips", std::to_string(anchor.count)},
                       {"ddsperf_max_ms", json_number(anchor.max)},
                       {"ddsperf_waitset_roundtrips", std::to_string(ws.count)},
                       {"ddsperf_waitset_max_ms", json_number(ws.max)}};
        if (!out_dir.empty()) write_comparison(out_dir, cmp);
      }
    };
    emit("dds_latency_", ours, "publish-to-receive latency (one way, stamp to take)");
    emit("dds_rtt_half_", ours_rtt,
         "round trip / 2 through an echoing receiver (measured as ddsperf measures)");
  }
  return rc;
}
