#include "tests/hil/soak_report.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>

#include "tests/hil/soak_latency.h"

namespace echosight::hil {

std::map<std::string, double> json_numbers(const std::string& t) {
  std::map<std::string, double> out;
  std::size_t i = 0;
  while ((i = t.find('"', i)) != std::string::npos) {
    const std::size_t j = t.find('"', i + 1);
    if (j == std::string::npos) break;
    std::size_t k = j + 1;
    while (k < t.size() && t[k] == ' ') ++k;
    if (k < t.size() && t[k] == ':') {
      ++k;
      while (k < t.size() && t[k] == ' ') ++k;
      char* end = nullptr;
      const double v = std::strtod(t.c_str() + k, &end);
      if (end != t.c_str() + k) out.emplace(t.substr(i + 1, j - i - 1), v);
    }
    i = j + 1;
  }
  return out;
}

namespace {

std::string slurp(const std::string& path) {
  std::ifstream f(path);
  std::stringstream s;
  s << f.rdbuf();
  return s.str();
}

struct Criterion {
  std::string name;
  bool pass;
  std::string value, limit, detail;
  bool measured = true;  // false: reported as not measured, left out of the verdict
};

const char* kFrameReasons[] = {"grabber.bad_size",         "grabber.bad_type",
                               "grabber.corrupt",          "grabber.bad_timestamp",
                               "grabber.no_frame_sync",    "grabber.stale_in_pipe",
                               "grabber.no_buffer",        "synchronizer.no_pose_in_time",
                               "synchronizer.pose_gap",    "synchronizer.before_first_pose",
                               "synchronizer.poses_ended", "synchronizer.overload",
                               "echo_filter.no_echo"};

std::string fmt(double v, const char* f = "%.3g") {
  char b[64];
  std::snprintf(b, sizeof b, f, v);
  return b;
}

}  // namespace

bool write_soak_report(const SoakRecord& r, std::string* summary_line) {
  const double wall0 = static_cast<double>(r.scan_start_wall_ns) * 1e-9;
  auto in_fault = [&](double t) {
    for (const auto& f : r.faults)
      if (t >= f.t0_s && t <= f.t1_s + 1.0) return true;
    return false;
  };

  // Status samples of the subscriber that stayed up.
  struct StatusLine {
    double t;
    std::map<std::string, double> v;
  };
  std::vector<StatusLine> status;
  {
    std::ifstream f(r.out_dir + "/status.jsonl");
    for (std::string line; std::getline(f, line);)
      if (!line.empty())
        status.push_back({0, json_numbers(line)}),
            status.back().t = status.back().v["t_receive_ns"] * 1e-9 - wall0;
  }
  // Accounting at every sample: the frame-drop reasons never exceed the frames not yet used,
  // and the frames in flight stay within what the rings can hold.
  int accounting_bad = 0;
  double worst_in_flight = 0;
  for (const auto& s : status) {
    double reasons = 0;
    for (const char* k : kFrameReasons) {
      auto it = s.v.find(k);
      if (it != s.v.end()) reasons += it->second;
    }
    const double in_flight = s.v.at("frames_in") - s.v.at("frames_used") - reasons;
    worst_in_flight = std::max(worst_in_flight, in_flight);
    if (in_flight < 0 || in_flight > 512) ++accounting_bad;
  }
  const std::string summary = slurp(r.out_dir + "/daemon/summary.json");
  const auto sj = json_numbers(summary);
  const double final_in_flight = sj.count("in_flight") ? sj.at("in_flight") : NAN;

  std::vector<Criterion> c;
  c.push_back({"no_crash", r.unexpected_exits == 0 && r.final_daemon_rc == 0,
               std::to_string(r.unexpected_exits) + " unexpected exits, final rc " +
                   std::to_string(r.final_daemon_rc),
               "0, rc 0", "echosightd exits only when the harness kills it"});
  c.push_back({"no_deadlock", r.final_stop_in_time, r.final_stop_in_time ? "stopped" : "hung",
               "SIGTERM to exit within 30 s", "drain, write outputs, exit"});
  c.push_back({"watchdog_never_trips", r.watchdog_trips == 0,
               std::to_string(r.watchdog_trips) + " trips, longest ping gap " +
                   fmt(r.max_watchdog_gap_s) + " s",
               "0 (WatchdogSec 2 s)", "WATCHDOG=1 on the harness's NOTIFY_SOCKET"});
  c.push_back({"frames_accounted_at_every_status",
               accounting_bad == 0 && !status.empty() && final_in_flight == 0,
               std::to_string(status.size()) + " samples, " + std::to_string(accounting_bad) +
                   " bad, worst in flight " + fmt(worst_in_flight) + ", final in flight " +
                   fmt(final_in_flight),
               "0 <= in - used - drops <= 512; 0 at the end", "status log + summary.json"});
  // Every fault shows in a counter at its time: the counter's rise from before the window to 5 s
  // after it (status samples come at 1 Hz; some faults are detected late, e.g. a stream reopens
  // after frames.stream_reconnect_s). No daemon restart falls in a fault window.
  std::vector<std::pair<std::string, double>> fault_seen;
  for (const auto& f : r.faults) {
    if (f.evidence.empty()) continue;
    double before = 0, after = 0;
    for (const auto& s : status) {
      auto it = s.v.find(f.evidence);
      if (it == s.v.end()) continue;
      if (s.t < f.t0_s) before = std::max(before, it->second);
      if (s.t <= f.t1_s + 5) after = std::max(after, it->second);
    }
    const double rise = after - before;
    fault_seen.emplace_back(f.name, rise);
    c.push_back(
        {"fault_visible:" + f.name, rise >= f.at_least,
         f.evidence + " rose by " + fmt(rise) + " (" + fmt(before) + " -> " + fmt(after) + ")",
         ">= " + fmt(f.at_least), "injected at " + fmt(f.t0_s) + " s"});
  }
  // RSS: slope over the longest daemon run after its warm-up (60 s: the bounded map is full by
  // then, see rig.toml).
  std::vector<double> rss_t, rss_mb;
  std::vector<int> rss_run;
  {
    std::ifstream f(r.out_dir + "/rss.csv");
    std::string line;
    std::getline(f, line);
    while (std::getline(f, line)) {
      double t, kib;
      int run;
      if (std::sscanf(line.c_str(), "%lf,%d,%lf", &t, &run, &kib) == 3)
        rss_t.push_back(t), rss_run.push_back(run), rss_mb.push_back(kib / 1024);
    }
  }
  // Least-squares slope (MB/h) of the longest run's samples from t_from on; first/last MB.
  struct Slope {
    double mb_h = NAN, first = NAN, last = NAN, from_s = NAN, to_s = NAN;
  };
  auto rss_slope = [&](double t_from, bool relative_to_run_start) {
    Slope out;
    std::map<int, std::vector<std::size_t>> by_run;
    for (std::size_t i = 0; i < rss_t.size(); ++i) by_run[rss_run[i]].push_back(i);
    std::size_t best_n = 0;
    for (const auto& [run, idx] : by_run) {
      if (idx.size() < 2) continue;
      const double t_begin = relative_to_run_start ? rss_t[idx.front()] + t_from : t_from;
      std::vector<std::size_t> use;
      for (std::size_t i : idx)
        if (rss_t[i] >= t_begin) use.push_back(i);
      if (use.size() < 10 || use.size() <= best_n) continue;
      best_n = use.size();
      double mt = 0, my = 0;
      for (std::size_t i : use) mt += rss_t[i], my += rss_mb[i];
      mt /= static_cast<double>(use.size()), my /= static_cast<double>(use.size());
      double sxy = 0, sxx = 0;
      for (std::size_t i : use)
        sxy += (rss_t[i] - mt) * (rss_mb[i] - my), sxx += (rss_t[i] - mt) * (rss_t[i] - mt);
      out.mb_h = sxx > 0 ? sxy / sxx * 3600 : NAN;
      out.first = rss_mb[use.front()], out.last = rss_mb[use.back()];
      out.from_s = rss_t[use.front()], out.to_s = rss_t[use.back()];
    }
    return out;
  };
  // Judged: after the map filled and every fault kind happened once, so the second round of
  // faults must add nothing. For information: from 60 s into the run, first-time costs included.
  const Slope judged = rss_slope(r.rss_judged_from_s, false), early = rss_slope(60, true);
  const double slope_mb_h = judged.mb_h;
  // The daemon's own view over the judged window (status counters process.*): the C heap in use
  // and held free, to tell a leak (in use grows) from allocator growth (free grows).
  auto status_at = [&](double t, const char* k) {
    double v = NAN;
    for (const auto& st : status) {
      if (st.t > t) break;
      auto it = st.v.find(k);
      if (it != st.v.end()) v = it->second / 1024;
    }
    return v;
  };
  const double heap0 = status_at(judged.from_s, "process.heap_in_use_kib"),
               heap1 = status_at(judged.to_s, "process.heap_in_use_kib"),
               free0 = status_at(judged.from_s, "process.heap_free_kib"),
               free1 = status_at(judged.to_s, "process.heap_free_kib");
  c.push_back({"rss_flat_after_warm_up", std::isfinite(slope_mb_h) && slope_mb_h <= 1.0,
               fmt(slope_mb_h) + " MB/h (" + fmt(judged.first) + " -> " + fmt(judged.last) +
                   " MB, " + fmt(judged.from_s, "%.0f") + " - " + fmt(judged.to_s, "%.0f") + " s)",
               "<= 1 MB/h",
               "least squares over the longest run after the first round of faults; from 60 s "
               "into the run, first-time costs included: " +
                   fmt(early.mb_h) + " MB/h (" + fmt(early.first) + " -> " + fmt(early.last) +
                   " MB); C heap in use " + fmt(heap0, "%.2f") + " -> " + fmt(heap1, "%.2f") +
                   " MB, held free " + fmt(free0, "%.2f") + " -> " + fmt(free1, "%.2f") + " MB"});
  // Reliable delivery to the subscriber that stayed up: every batch of every daemon run.
  const auto steady = json_numbers(slurp(r.out_dir + "/headset-steady/latency.json"));
  double published = 0, run_max = 0, prev_in = -1;
  for (const auto& s : status) {
    const double in = s.v.at("frames_in");
    if (prev_in >= 0 && in < prev_in) published += run_max, run_max = 0;  // a new daemon run
    run_max = std::max(run_max, s.v.at("batches_published"));
    prev_in = in;
  }
  published += run_max;
  const double final_published = sj.count("batches_published") ? sj.at("batches_published") : 0;
  (void)final_published;
  std::string lat_text = slurp(r.out_dir + "/headset-steady/latency.json");
  const std::size_t fp = lat_text.find("\"frame_points\"");
  const auto fpn = json_numbers(fp == std::string::npos ? "" : lat_text.substr(fp));
  const double received = fpn.count("received") ? fpn.at("received") : 0;
  const double out_of_order = fpn.count("out_of_order") ? fpn.at("out_of_order") : -1;
  c.push_back(
      {"reliable_delivery_to_a_steady_subscriber",
       received >= published && out_of_order == 0 && received > 0,
       fmt(received, "%.0f") + " received, >= " + fmt(published, "%.0f") +
           " published by the last status of each run; " + fmt(out_of_order, "%.0f") +
           " out of order",
       "received >= published, 0 out of order",
       "batches published after a run's last status (before its kill) may add to received"});
  // A slow subscriber must fall behind (the fault was real) without the daemon skipping a batch
  // for it (batches_not_published counts batches the publisher's tap could not take) or the
  // steady subscriber missing one (the criterion above).
  for (const auto& sl : r.slow_subscribers) {
    const std::string t = slurp(r.out_dir + "/" + sl.dir + "/latency.json");
    const std::size_t at = t.find("\"frame_points\"");
    const auto n = json_numbers(at == std::string::npos ? "" : t.substr(at));
    const double got = n.count("received") ? n.at("received") : NAN;
    const StatusLine *a = nullptr, *b = nullptr;
    for (const auto& st : status) {
      if (!a && st.t >= sl.t0_s) a = &st;
      if (st.t <= sl.t1_s) b = &st;
    }
    auto val = [](const StatusLine* x, const char* k) -> double {
      if (!x) return NAN;
      auto it = x->v.find(k);
      return it == x->v.end() ? NAN : it->second;
    };
    const double pub = val(b, "batches_published") - val(a, "batches_published");
    const double skipped = val(b, "batches_not_published") - val(a, "batches_not_published");
    c.push_back(
        {"slow_subscriber_does_not_slow_the_daemon:" + sl.dir,
         std::isfinite(got) && std::isfinite(pub) && got < 0.8 * pub && skipped == 0,
         "slow headset took " + fmt(got, "%.0f") + " of " + fmt(pub, "%.0f") +
             " batches published in its window; the daemon skipped " + fmt(skipped, "%.0f"),
         "took < 80 % (it fell behind); 0 skipped",
         "echosight-headset --slow-ms from " + fmt(sl.t0_s) + " to " + fmt(sl.t1_s) + " s"});
  }
  // Latency: capture to receipt in the steady headset, outside and during the fault windows.
  std::vector<double> lat_all, lat_calm, lat_fault, lat_t, lat_rx_t;
  {
    std::ifstream f(r.out_dir + "/headset-steady/latency.csv");
    std::string line;
    std::getline(f, line);
    while (std::getline(f, line)) {
      long long rx, cap;
      unsigned pts;
      if (std::sscanf(line.c_str(), "%lld,%lld,%u", &rx, &cap, &pts) != 3) continue;
      const double ms = static_cast<double>(rx - cap) * 1e-6;
      const double t = static_cast<double>(cap) * 1e-9 - wall0;
      lat_all.push_back(ms), lat_t.push_back(t);
      lat_rx_t.push_back(static_cast<double>(rx) * 1e-9 - wall0);
      (in_fault(t) ? lat_fault : lat_calm).push_back(ms);
    }
  }
  // Publishing again after the kill: the first frame batch the steady headset received after
  // the restart (nothing is published between the kill and the restart), and the first status
  // sample of the new run.
  for (double t_restart : r.restart_spawn_s) {
    double first_status = NAN, first_batch = NAN;
    prev_in = -1;
    for (const auto& s : status) {
      const double in = s.v.at("frames_in");
      if (s.t > t_restart && prev_in >= 0 && in < prev_in) {
        first_status = s.t;
        break;
      }
      prev_in = in;
    }
    for (double t : lat_rx_t)
      if (t > t_restart) {
        first_batch = t;
        break;
      }
    c.push_back({"publishing_within_2_s_of_restart",
                 std::isfinite(first_batch) && first_batch - t_restart <= 2.0,
                 fmt(first_batch - t_restart) + " s to the first frame batch at the headset (" +
                     fmt(first_status - t_restart) + " s to the first status)",
                 "<= 2 s", "restarted at " + fmt(t_restart) + " s"});
  }
  // Heap allocations after the warm-up, per thread, summed over every daemon run (a run the
  // harness SIGKILLed leaves its counter's last dump, at most 5 s old; alloc_count_preload.cpp).
  // The steady-state stages must allocate nothing; the grabber's OpenCV / FFmpeg decoder does
  // (documented), and the other threads (DDS, inference, main) are reported for information.
  std::map<std::string, std::uint64_t> allocs;
  int reports = 0;
  double counted_s = 0;
  for (const std::string& path : r.alloc_reports) {
    std::ifstream f(path);
    if (!f.good()) continue;
    ++reports;
    for (std::string line; std::getline(f, line);) {
      if (line.rfind("# counted_s ", 0) == 0) counted_s += std::atof(line.c_str() + 12);
      if (line.empty() || line[0] == '#') continue;
      std::istringstream in(line);
      std::string name;
      unsigned long long n = 0, bytes = 0;
      if (in >> name >> n >> bytes) allocs[name] += n;
    }
  }
  std::uint64_t stage_allocs = 0;
  std::string alloc_detail;
  // A thread that never allocated writes no line: show the stage threads' zeros too.
  if (!allocs.empty())
    for (const char* st : {"es-grabber", "es-pose", "es-sync", "es-echo", "es-backproj", "es-hash"})
      allocs.try_emplace(st, 0);
  for (const auto& [name, n] : allocs) {
    for (const char* st : {"es-grabber", "es-pose", "es-sync", "es-echo", "es-backproj", "es-hash"})
      if (name == st) stage_allocs += n;
    alloc_detail += (alloc_detail.empty() ? "" : ", ") + name + " " + std::to_string(n);
  }
  // At least 10 s counted: an empty count of a run that ended in its warm-up proves nothing.
  if (r.alloc_counted && reports > 0)
    c.push_back(
        {"zero_heap_allocations_in_steady_state_stages", stage_allocs == 0 && counted_s >= 10,
         std::to_string(stage_allocs) + " in es-grabber/pose/sync/echo/backproj/hash over " +
             fmt(counted_s) + " s (" + std::to_string(reports) + " of " +
             std::to_string(r.alloc_reports.size()) + " runs reported)",
         "0 after 20 s, over >= 10 s", "every thread, all runs: " + alloc_detail});
  else
    c.push_back({"zero_heap_allocations_in_steady_state_stages", false, "not measured", "0",
                 r.alloc_counted ? "no run wrote an allocation report"
                                 : "no allocation counter in this build (sanitizer build?)",
                 false});

  // One percentile rule for the whole report (soak_latency.h).
  const LegStats la = leg_stats(lat_all), lc = leg_stats(lat_calm), lf = leg_stats(lat_fault);
  const LatencySplit split = read_latency_split(r.out_dir + "/headset-steady/trace.csv",
                                                r.scan_start_monotonic_ns, in_fault);

  // Cyclictest: the scheduling-jitter floor of the machine.
  double cyc_avg = NAN, cyc_max = NAN;
  {
    const std::size_t a = r.cyclictest_output.find("Avg:"), m = r.cyclictest_output.find("Max:");
    if (a != std::string::npos) cyc_avg = std::atof(r.cyclictest_output.c_str() + a + 4);
    if (m != std::string::npos) cyc_max = std::atof(r.cyclictest_output.c_str() + m + 4);
  }

  // Issue #23: what the diver sees of the object, capture -> on the steady headset (the worker's
  // results carry the capture stamp of the newest frame they saw): the labelled object
  // (rt/echosight/segmentation), the completed object (rt/echosight/completed_objects), and the
  // scene (stamped when its snapshot was copied) for comparison.
  struct ResultLatency {
    const char* name;  // the report's row
    const char* key;   // latency.json's object
    double received = NAN, p50 = NAN, p99 = NAN, max = NAN;
  };
  ResultLatency results[] = {{"labelled object (segmentation)", "segmentation"},
                             {"completed object", "completed_objects"},
                             {"scene", "scene"}};
  for (ResultLatency& x : results) {
    const std::size_t at = lat_text.find(std::string("\"") + x.key + "\"");
    if (at == std::string::npos) continue;
    const auto n = json_numbers(lat_text.substr(at));
    auto get = [&](const char* k) { return n.count(k) ? n.at(k) : NAN; };
    x.received = get("received"), x.p50 = get("p50_ms"), x.p99 = get("p99_ms");
    x.max = get("max_ms");
  }
  if (r.inference)
    c.push_back({"labelled_and_completed_object_reach_the_headset",
                 results[0].received > 0 && results[1].received > 0,
                 fmt(results[0].received, "%.0f") + " segmentations, " +
                     fmt(results[1].received, "%.0f") + " completed objects received",
                 "> 0 each",
                 "the steady headset's latency.json (segmentation, completed_objects)"});

  bool all = true;
  for (const auto& x : c) all = all && (x.pass || !x.measured);

  // report.json
  {
    std::ofstream j(r.out_dir + "/report.json");
    j << "{\n  \"schema\": \"echosight.soak/1\",\n  \"duration_s\": " << r.duration_s
      << ",\n  \"fps\": " << r.fps << ",\n  \"inference\": " << (r.inference ? "true" : "false")
      << ",\n  \"pass\": " << (all ? "true" : "false") << ",\n  \"criteria\": [\n";
    for (std::size_t i = 0; i < c.size(); ++i)
      j << "    {\"name\": \"" << c[i].name << "\", \"pass\": "
        << (!c[i].measured ? "null"
            : c[i].pass    ? "true"
                           : "false")
        << ", \"value\": \"" << c[i].value << "\", \"limit\": \"" << c[i].limit
        << "\", \"detail\": \"" << c[i].detail << "\"}" << (i + 1 < c.size() ? "," : "") << "\n";
    j << "  ],\n  \"faults\": [\n";
    for (std::size_t i = 0; i < r.faults.size(); ++i)
      j << "    {\"name\": \"" << r.faults[i].name << "\", \"t0_s\": " << r.faults[i].t0_s
        << ", \"t1_s\": " << r.faults[i].t1_s << ", \"evidence\": \"" << r.faults[i].evidence
        << "\"}" << (i + 1 < r.faults.size() ? "," : "") << "\n";
    auto lj = [&](const char* name, const LegStats& s, bool comma) {
      j << "    \"" << name << "\": {\"batches\": " << s.n << ", \"p50_ms\": " << fmt(s.p50, "%.4f")
        << ", \"p99_ms\": " << fmt(s.p99, "%.4f") << ", \"p999_ms\": " << fmt(s.p999, "%.4f")
        << ", \"max_ms\": " << fmt(s.max, "%.4f") << "}" << (comma ? "," : "") << "\n";
    };
    j << "  ],\n  \"capture_to_object_on_headset\": {";
    for (std::size_t i = 0; i < std::size(results); ++i)
      j << (i ? ", " : "") << "\"" << results[i].key
        << "\": {\"received\": " << fmt(results[i].received, "%.0f")
        << ", \"p50_ms\": " << fmt(results[i].p50, "%.4f")
        << ", \"p99_ms\": " << fmt(results[i].p99, "%.4f")
        << ", \"max_ms\": " << fmt(results[i].max, "%.4f") << "}";
    j << "},\n  \"capture_to_headset_latency\": {\n";
    lj("all", la, true);
    lj("outside_faults", lc, true);
    lj("during_faults", lf, false);
    j << "  },\n  \"latency_by_stage\": " << latency_split_json(split)
      << ",\n  \"cyclictest_us\": {\"avg\": " << fmt(cyc_avg) << ", \"max\": " << fmt(cyc_max)
      << "},\n  \"daemon_starts\": " << r.daemon_starts
      << ",\n  \"can_bus\": {\"forwarded\": " << r.bus_frames_forwarded
      << ", \"lost_no_host\": " << r.bus_frames_lost << "}\n}\n";
  }
  // report.md
  {
    std::ofstream m(r.out_dir + "/report.md");
    m << "# Soak report: " << (all ? "PASS" : "FAIL") << "\n\n"
      << r.duration_s << " s at " << r.fps << " frames/s, inference "
      << (r.inference ? "on" : "off") << ", " << r.daemon_starts
      << " daemon starts. Plots: latency_over_time.png, "
      << "rss_over_time.png, drops_over_time.png.\n\n| criterion | pass | measured | limit "
         "|\n|---|---|---|---|\n";
    for (const auto& x : c)
      m << "| " << x.name << " | "
        << (!x.measured ? "not measured"
            : x.pass    ? "yes"
                        : "**no**")
        << " | " << x.value << " | " << x.limit << " |\n";
    m << "\n## Faults\n\n| fault | window (s) | evidence | rise over the window "
         "|\n|---|---|---|---|\n";
    for (std::size_t i = 0; i < r.faults.size(); ++i) {
      double seen = NAN;
      for (const auto& [n, v] : fault_seen)
        if (n == r.faults[i].name) seen = v;
      m << "| " << r.faults[i].name << " | " << fmt(r.faults[i].t0_s, "%.1f") << " - "
        << fmt(r.faults[i].t1_s, "%.1f") << " | "
        << (r.faults[i].evidence.empty() ? "-" : r.faults[i].evidence) << " | " << fmt(seen)
        << " |\n";
    }
    m << "\n## Capture to headset latency (ms)\n\n| | batches | p50 | p99 | p99.9 | max "
         "|\n|---|---|---|---|---|---|\n";
    for (const auto& [name, s] : {std::pair<const char*, LegStats>{"all", la},
                                  {"outside faults", lc},
                                  {"during faults", lf}})
      m << "| " << name << " | " << s.n << " | " << fmt(s.p50) << " | " << fmt(s.p99) << " | "
        << fmt(s.p999) << " | " << fmt(s.max) << " |\n";
    m << "\n## Capture to the object on the headset (ms)\n\nFrom the capture of the newest frame "
         "in the map a result was computed from to the steady headset's receipt of it (the "
         "scene: from its snapshot).\n\n| result | received | p50 | p99 | max |\n"
         "|---|---|---|---|---|\n";
    for (const ResultLatency& x : results)
      m << "| " << x.name << " | " << fmt(x.received, "%.0f") << " | " << fmt(x.p50) << " | "
        << fmt(x.p99) << " | " << fmt(x.max) << " |\n";
    m << "\n## Capture to headset latency by stage (ms)\n\nEach leg ends when the next stage "
         "handed the frame on (its wait in that stage's input ring included); transport is "
         "from dds_write to the steady headset's take (docs/hil-soak.md).\n\n"
      << latency_split_markdown(split);
    m << "\ncyclictest (the machine's scheduling-jitter floor): avg " << fmt(cyc_avg) << " us, max "
      << fmt(cyc_max) << " us.\n";
  }
  // Plots.
  std::vector<PlotWindow> windows;
  for (const auto& f : r.faults)
    windows.push_back({f.t0_s, std::max(f.t1_s, f.t0_s + 0.5), f.name});
  std::string err;
  bool plots_ok = true;
  {
    PlotSpec p{"Capture to headset latency per frame batch",
               "scan time (s)",
               "ms (log)",
               true,
               {},
               windows};
    p.series.push_back({"frame batch", lat_t, lat_all, true});
    plots_ok = write_plot_png(r.out_dir + "/latency_over_time.png", p, &err) && plots_ok;
  }
  {
    PlotSpec p{"echosightd resident memory", "scan time (s)", "MB", false, {}, windows};
    p.series.push_back({"RSS", rss_t, rss_mb, false});
    // The heap is a few MB of a ~640 MB RSS (mlockall'd rings, pools, map): shown offset to the
    // RSS at the first sample so both changes read on one axis.
    PlotSeries heap{"C heap in use (offset to RSS)", {}, {}, false};
    double offset = NAN;
    for (const auto& st : status) {
      auto it = st.v.find("process.heap_in_use_kib");
      if (it == st.v.end() || rss_mb.empty()) continue;
      if (!std::isfinite(offset)) offset = rss_mb.back() - it->second / 1024;
      heap.x.push_back(st.t), heap.y.push_back(it->second / 1024 + offset);
    }
    if (!heap.x.empty()) p.series.push_back(std::move(heap));
    plots_ok = write_plot_png(r.out_dir + "/rss_over_time.png", p, &err) && plots_ok;
  }
  {
    PlotSpec p{
        "Drops and fault counters (status samples)", "scan time (s)", "count", false, {}, windows};
    for (const char* k :
         {"grabber.no_frame_sync", "grabber.stale_in_pipe", "synchronizer.pose_gap",
          "synchronizer.no_pose_in_time", "frames.pulses_without_frame", "poses.rejected_bad_crc",
          "poses.counter_gaps", "segmentation.budget_miss"}) {
      PlotSeries s{k, {}, {}, false};
      for (const auto& st : status) {
        auto it = st.v.find(k);
        if (it != st.v.end()) s.x.push_back(st.t), s.y.push_back(it->second);
      }
      if (!s.x.empty()) p.series.push_back(std::move(s));
    }
    plots_ok = write_plot_png(r.out_dir + "/drops_over_time.png", p, &err) && plots_ok;
  }
  if (!plots_ok) std::fprintf(stderr, "soak: %s\n", err.c_str());
  int passed = 0, measured = 0;
  for (const auto& x : c) passed += x.pass && x.measured, measured += x.measured;
  *summary_line = std::string(all ? "PASS" : "FAIL") + ": " + std::to_string(passed) + "/" +
                  std::to_string(measured) + " criteria; capture-to-headset p99 " + fmt(la.p99) +
                  " ms; RSS slope " + fmt(slope_mb_h) + " MB/h";
  return all;
}

}  // namespace echosight::hil
