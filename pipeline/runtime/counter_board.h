#pragma once
// CounterBoard: every named counter of a running pipeline (each stage's drops by reason, the
// frame and pose sources' own counters) as one flat list of (name, value) that a stage thread
// can read without allocating - for the status topic, which carries them all so that each
// injected fault is visible to the glasses and to the soak harness.
// Names are registered once on the main thread before the stage threads start (they never
// change after: their c_str() stays valid); values are refreshed by the main thread
// (Pipeline::sample_counters, which may allocate: source counters come as vectors) and read
// by any thread (relaxed atomics: each value stands on its own - a monotonic counter, or one of
// the process.* memory gauges).
#include <array>
#include <atomic>
#include <cstdint>
#include <string>
#include <vector>

namespace echosight {

class CounterBoard {
 public:
  static constexpr int kMax = 128;

  CounterBoard() { names_.reserve(kMax); }
  // Index of the new entry, or -1 when the board is full (the counter is then left out).
  int add(std::string name) {
    if (static_cast<int>(names_.size()) >= kMax) return -1;
    names_.push_back(std::move(name));
    size_.store(static_cast<int>(names_.size()), std::memory_order_release);
    return static_cast<int>(names_.size()) - 1;
  }
  void set(int i, std::uint64_t v) noexcept {
    if (i >= 0 && i < kMax) values_[i].store(v, std::memory_order_relaxed);
  }
  int size() const noexcept { return size_.load(std::memory_order_acquire); }
  const char* name(int i) const noexcept { return names_[static_cast<std::size_t>(i)].c_str(); }
  std::uint64_t value(int i) const noexcept { return values_[i].load(std::memory_order_relaxed); }

 private:
  std::vector<std::string> names_;
  std::array<std::atomic<std::uint64_t>, kMax> values_{};
  std::atomic<int> size_{0};
};

}  // namespace echosight
