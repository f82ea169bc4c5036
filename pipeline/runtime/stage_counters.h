#pragma once
// StageCounters: what one stage has seen, for the summary, the status report and SIGUSR1.
// in / out / drops by named reason; one writer (the stage's thread), any reader.
// Reason names are string literals registered at construction, so nothing allocates later.
#include <atomic>
#include <cstdint>

#include "pipeline/runtime/latency_histogram.h"

namespace echosight {

class StageCounters {
 public:
  static constexpr int kMaxReasons = 16;

  explicit StageCounters(const char* stage_name) : name_(stage_name) {}

  // Returns the reason's index (registration order); call before the stage starts.
  int add_reason(const char* reason) {
    reasons_[n_reasons_] = reason;
    return n_reasons_++;
  }

  void count_in(std::uint64_t n = 1) noexcept { bump(in_, n); }
  void count_out(std::uint64_t n = 1) noexcept { bump(out_, n); }
  void count_drop(int reason, std::uint64_t n = 1) noexcept { bump(drops_[reason], n); }

  const char* name() const noexcept { return name_; }
  std::uint64_t in() const noexcept { return in_.load(std::memory_order_relaxed); }
  std::uint64_t out() const noexcept { return out_.load(std::memory_order_relaxed); }
  int reason_count() const noexcept { return n_reasons_; }
  const char* reason_name(int i) const noexcept { return reasons_[i]; }
  std::uint64_t drops(int i) const noexcept { return drops_[i].load(std::memory_order_relaxed); }
  std::uint64_t total_drops() const noexcept {
    std::uint64_t s = 0;
    for (int i = 0; i < n_reasons_; ++i) s += drops(i);
    return s;
  }

  // Time the stage spent on one message (service time).
  LatencyHistogram service;

 private:
  static void bump(std::atomic<std::uint64_t>& a, std::uint64_t n) noexcept {
    a.store(a.load(std::memory_order_relaxed) + n, std::memory_order_relaxed);
  }
  const char* name_;
  std::atomic<std::uint64_t> in_{0};
  std::atomic<std::uint64_t> out_{0};
  std::atomic<std::uint64_t> drops_[kMaxReasons] = {};
  const char* reasons_[kMaxReasons] = {};
  int n_reasons_ = 0;
};

}  // namespace echosight
