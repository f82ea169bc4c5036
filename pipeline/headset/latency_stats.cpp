#include "pipeline/headset/latency_stats.h"

#include <algorithm>
#include <cmath>
#include <cstdio>

namespace echosight::headset {

double LatencyStats::percentile(double q) const {
  if (v_.empty()) return 0;
  std::vector<double> s = v_;
  const auto k =
      static_cast<std::size_t>(std::ceil(q * static_cast<double>(s.size()))) - (q > 0 ? 1 : 0);
  std::nth_element(s.begin(), s.begin() + static_cast<std::ptrdiff_t>(std::min(k, s.size() - 1)),
                   s.end());
  return s[std::min(k, s.size() - 1)];
}

double LatencyStats::max() const {
  return v_.empty() ? 0 : *std::max_element(v_.begin(), v_.end());
}

std::string LatencyStats::json() const {
  char b[160];
  std::snprintf(b, sizeof b,
                "{\"count\": %zu, \"p50_ms\": %.4f, \"p99_ms\": %.4f, \"max_ms\": %.4f}", count(),
                percentile(0.5), percentile(0.99), max());
  return b;
}

}  // namespace echosight::headset
