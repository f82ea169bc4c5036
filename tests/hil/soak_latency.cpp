#include "tests/hil/soak_latency.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>

namespace echosight::hil {

const char* const LatencySplit::kNames[LatencySplit::kLegs] = {
    "grab", "pose_wait", "echo_filter", "back_projection", "hash", "publish", "transport", "total"};

namespace {
double rank(const std::vector<double>& sorted, double q) {
  return sorted[static_cast<std::size_t>(std::llround(q * static_cast<double>(sorted.size() - 1)))];
}
std::string num(double v) {
  if (!std::isfinite(v)) return "null";
  char b[32];
  std::snprintf(b, sizeof b, "%.4f", v);
  return b;
}
std::string cell(double v) {
  char b[32];
  std::snprintf(b, sizeof b, "%.3g", v);
  return b;
}
}  // namespace

LegStats leg_stats(std::vector<double> ms) {
  LegStats s;
  s.n = ms.size();
  if (ms.empty()) {
    s.p50 = s.p99 = s.p999 = s.max = NAN;
    return s;
  }
  std::sort(ms.begin(), ms.end());
  s.p50 = rank(ms, 0.5), s.p99 = rank(ms, 0.99), s.p999 = rank(ms, 0.999), s.max = ms.back();
  return s;
}

LatencySplit read_latency_split(const std::string& trace_csv, long long scan0_monotonic_ns,
                                const std::function<bool(double)>& in_fault) {
  LatencySplit out;
  std::vector<double> all[LatencySplit::kLegs], calm[LatencySplit::kLegs],
      fault[LatencySplit::kLegs];
  std::ifstream f(trace_csv);
  std::string line;
  std::getline(f, line);  // header
  while (std::getline(f, line)) {
    if (line.empty()) continue;
    unsigned long long seq;
    long long t[8];
    unsigned points;
    const int got =
        std::sscanf(line.c_str(), "%llu,%lld,%lld,%lld,%lld,%lld,%lld,%lld,%lld,%u", &seq, &t[0],
                    &t[1], &t[2], &t[3], &t[4], &t[5], &t[6], &t[7], &points);
    bool ordered = got == 10;
    for (int i = 0; ordered && i < 7; ++i) ordered = t[i + 1] >= t[i];
    if (!ordered) {
      ++out.malformed;
      continue;
    }
    ++out.frames;
    const bool during = in_fault(static_cast<double>(t[0] - scan0_monotonic_ns) * 1e-9);
    for (int i = 0; i < LatencySplit::kLegs; ++i) {
      const double ms = static_cast<double>(i < 7 ? t[i + 1] - t[i] : t[7] - t[0]) * 1e-6;
      all[i].push_back(ms);
      (during ? fault : calm)[i].push_back(ms);
    }
  }
  for (int i = 0; i < LatencySplit::kLegs; ++i) {
    out.all[i] = leg_stats(std::move(all[i]));
    out.outside[i] = leg_stats(std::move(calm[i]));
    out.during[i] = leg_stats(std::move(fault[i]));
  }
  return out;
}

std::string latency_split_json(const LatencySplit& s) {
  std::ostringstream j;
  auto group = [&](const char* name, const LegStats* legs) {
    j << "\"" << name << "\": {";
    for (int i = 0; i < LatencySplit::kLegs; ++i)
      j << (i ? ", " : "") << "\"" << LatencySplit::kNames[i] << "\": {\"n\": " << legs[i].n
        << ", \"p50_ms\": " << num(legs[i].p50) << ", \"p99_ms\": " << num(legs[i].p99)
        << ", \"p999_ms\": " << num(legs[i].p999) << ", \"max_ms\": " << num(legs[i].max) << "}";
    j << "}";
  };
  j << "{\"frames\": " << s.frames << ", \"malformed\": " << s.malformed << ", ";
  group("all", s.all);
  j << ", ";
  group("outside_faults", s.outside);
  j << ", ";
  group("during_faults", s.during);
  j << "}";
  return j.str();
}

std::string latency_split_markdown(const LatencySplit& s) {
  std::ostringstream m;
  m << "| leg | p50 | p99 | p99.9 | max | during faults: p50 | p99 | p99.9 | max |\n"
       "|---|---|---|---|---|---|---|---|---|\n";
  for (int i = 0; i < LatencySplit::kLegs; ++i) {
    const LegStats &a = s.outside[i], &b = s.during[i];
    m << "| " << LatencySplit::kNames[i] << " | " << cell(a.p50) << " | " << cell(a.p99) << " | "
      << cell(a.p999) << " | " << cell(a.max) << " | " << cell(b.p50) << " | " << cell(b.p99)
      << " | " << cell(b.p999) << " | " << cell(b.max) << " |\n";
  }
  m << "\n"
    << s.frames << " frames traced (" << s.outside[7].n << " outside the fault windows, "
    << s.during[7].n << " during), " << s.malformed << " malformed rows.\n";
  return m.str();
}

}  // namespace echosight::hil
