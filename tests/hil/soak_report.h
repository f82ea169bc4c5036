#pragma once
// The soak's verdict: reads what the rig left in the output folder (the steady headset's status
// and latency logs, the RSS samples, the final summary.json, cyclictest's output) plus the
// harness's own record (fault windows, restarts, watchdog gaps), checks each pass criterion of
// docs/hil-soak.md and writes report.json, report.md and the PNG plots.
#include <map>
#include <string>
#include <vector>

#include "tests/hil/soak_plot.h"

namespace echosight::hil {

struct SoakFault {
  std::string name;      // e.g. "can.bad_crc"
  double t0_s, t1_s;     // window, seconds since the scan started
  std::string evidence;  // the counter that must move, e.g. "poses.rejected_bad_crc"
  double at_least = 1;   // ... by at least this much
};

// A slow subscriber's life: the headset started with --slow-ms for [t0_s, t1_s], its folder.
struct SlowSubscriber {
  double t0_s = 0, t1_s = 0;
  std::string dir;
};

struct SoakRecord {
  std::string out_dir;
  double duration_s = 0, fps = 0;
  bool inference = true;
  long long scan_start_wall_ns = 0;       // CLOCK_REALTIME of scan time 0 (the logs are wall clock)
  long long scan_start_monotonic_ns = 0;  // the same instant, CLOCK_MONOTONIC (the trace log)
  // RSS is judged from here (scan s): after the map has filled and every fault kind has
  // happened once (first-time costs), so the repeated faults after it must add nothing.
  double rss_judged_from_s = 60;
  std::vector<SoakFault> faults;
  std::vector<SlowSubscriber> slow_subscribers;
  int daemon_starts = 0, unexpected_exits = 0, watchdog_trips = 0;
  double max_watchdog_gap_s = 0;
  std::vector<double> restart_spawn_s;  // harness restarts after a kill, scan seconds
  int final_daemon_rc = -1;
  bool final_stop_in_time = false;
  std::vector<std::pair<std::string, int>> rig_exit_codes;
  std::string cyclictest_output;
  std::uint64_t bus_frames_forwarded = 0, bus_frames_lost = 0;
  bool alloc_counted = false;              // the daemon ran with the allocation counter preloaded
  std::vector<std::string> alloc_reports;  // each daemon run's per-thread counts
};

// Returns true when every criterion passed.
bool write_soak_report(const SoakRecord& r, std::string* summary_line);

// Flat "key": number pairs of a JSON text (nested keys by their own name).
std::map<std::string, double> json_numbers(const std::string& text);

}  // namespace echosight::hil
