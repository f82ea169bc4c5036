#pragma once
// LatencyStats: latencies in milliseconds, kept whole (a headset session is minutes, not days),
// summarised as p50 / p99 / max. Not real-time code: the headset tool may allocate.
#include <string>
#include <vector>

namespace echosight::headset {

class LatencyStats {
 public:
  void add(double ms) { v_.push_back(ms); }
  std::size_t count() const { return v_.size(); }
  double percentile(double q) const;  // nearest rank; 0 when empty
  double max() const;
  // {"count": n, "p50_ms": .., "p99_ms": .., "max_ms": ..}
  std::string json() const;

 private:
  std::vector<double> v_;
};

}  // namespace echosight::headset
