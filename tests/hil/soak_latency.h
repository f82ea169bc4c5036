#pragma once
// The soak's latency split: the steady headset's trace log (echosight-headset --trace-log: each
// frame's stage stamps joined with its receipt) read into per-leg statistics - grab, waiting for
// the pose, echo filter, back-projection, hash, publish, transport, and the whole capture to
// headset - over all frames, outside the fault windows and during them (docs/hil-soak.md).
#include <functional>
#include <string>
#include <vector>

namespace echosight::hil {

struct LegStats {
  std::size_t n = 0;
  double p50 = 0, p99 = 0, p999 = 0, max = 0;  // ms; NaN when n == 0
};
LegStats leg_stats(std::vector<double> ms);

struct LatencySplit {
  static constexpr int kLegs = 8;  // the seven legs, then "total" (capture -> headset)
  static const char* const kNames[kLegs];
  std::size_t frames = 0;     // rows read
  std::size_t malformed = 0;  // rows that were not 10 numbers in stamp order
  LegStats all[kLegs], outside[kLegs], during[kLegs];
};

// trace_csv: the log; scan0_monotonic_ns: CLOCK_MONOTONIC of scan time 0; in_fault(t): whether
// scan time t (s) lies in a fault window.
LatencySplit read_latency_split(const std::string& trace_csv, long long scan0_monotonic_ns,
                                const std::function<bool(double)>& in_fault);

// JSON object {"frames": n, "all": {"grab": {...}, ...}, "outside_faults": ..., "during_faults":
// ...}
std::string latency_split_json(const LatencySplit& s);
// Markdown table: one row per leg, p50 / p99 / p99.9 / max outside and during faults.
std::string latency_split_markdown(const LatencySplit& s);

}  // namespace echosight::hil
