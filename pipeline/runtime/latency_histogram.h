#pragma once
// LatencyHistogram: log-linear buckets of nanosecond durations (HdrHistogram's layout: 16
// linear sub-buckets per power of two, so any reported percentile is within 1/16 = 6.25% of the
// true value) in a fixed array: recording never allocates.
//
// Contract: one writer thread calls record(); any thread may read (percentile, count, max) at
// any time, e.g. from the SIGUSR1 report, and sees a slightly stale but consistent-enough view.
#include <atomic>
#include <cstdint>

namespace echosight {

class LatencyHistogram {
 public:
  static constexpr int kSubBits = 4;
  static constexpr int kSub = 1 << kSubBits;
  static constexpr int kMaxExp = 42;  // ~73 minutes in ns; larger values land in the last bucket
  static constexpr int kBuckets = (kMaxExp + 1) * kSub;

  void record(std::int64_t ns) noexcept {
    const std::uint64_t v = ns < 0 ? 0 : static_cast<std::uint64_t>(ns);
    bump(counts_[index_of(v)]);
    bump(total_);
    if (v > max_.load(std::memory_order_relaxed)) max_.store(v, std::memory_order_relaxed);
    sum_.store(sum_.load(std::memory_order_relaxed) + v, std::memory_order_relaxed);
  }

  std::uint64_t count() const noexcept { return total_.load(std::memory_order_relaxed); }
  std::uint64_t max_ns() const noexcept { return max_.load(std::memory_order_relaxed); }
  double mean_ns() const noexcept {
    const auto n = count();
    return n ? static_cast<double>(sum_.load(std::memory_order_relaxed)) / n : 0.0;
  }
  // Upper edge of the bucket holding quantile q in [0, 1] (0 when empty), capped at max.
  std::uint64_t percentile_ns(double q) const noexcept {
    const std::uint64_t n = count();
    if (n == 0) return 0;
    std::uint64_t rank = static_cast<std::uint64_t>(q * static_cast<double>(n) + 0.5);
    if (rank < 1) rank = 1;
    if (rank > n) rank = n;
    std::uint64_t seen = 0;
    for (int i = 0; i < kBuckets; ++i) {
      seen += counts_[i].load(std::memory_order_relaxed);
      if (seen >= rank) {
        const std::uint64_t edge = upper_edge(i);
        const std::uint64_t mx = max_ns();
        return edge < mx ? edge : mx;
      }
    }
    return max_ns();
  }

  static int index_of(std::uint64_t v) noexcept {
    if (v < kSub) return static_cast<int>(v);
    const int msb = 63 - __builtin_clzll(v);
    int exp = msb - kSubBits + 1;  // >= 1
    if (exp > kMaxExp) return kBuckets - 1;
    const int sub = static_cast<int>((v >> (msb - kSubBits)) & (kSub - 1));
    return exp * kSub + sub;
  }
  static std::uint64_t upper_edge(int i) noexcept {
    const int exp = i / kSub, sub = i % kSub;
    if (exp == 0) return static_cast<std::uint64_t>(sub);
    const int shift = exp - 1;
    return ((static_cast<std::uint64_t>(kSub + sub) + 1) << shift) - 1;
  }

 private:
  static void bump(std::atomic<std::uint64_t>& a) noexcept {
    a.store(a.load(std::memory_order_relaxed) + 1, std::memory_order_relaxed);
  }
  std::atomic<std::uint64_t> counts_[kBuckets] = {};
  std::atomic<std::uint64_t> total_{0};
  std::atomic<std::uint64_t> max_{0};
  std::atomic<std::uint64_t> sum_{0};
};

}  // namespace echosight
