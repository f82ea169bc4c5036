#pragma once
// LatestValue<T>: one writer thread hands its newest sample of T to one reader thread, each
// side at its own pace, neither ever waiting (a triple buffer: the writer fills its buffer and
// swaps it with the middle one; the reader swaps the middle one for its own when it is newer).
//
// Contract
// - Storage is three T, allocated with the object; nothing allocates afterwards. T must be
//   trivially copyable (it is copied whole).
// - Exactly one writer thread calls write(); exactly one reader thread calls read(). The reader
//   sees whole samples only, never a mix of two, and every sample it sees is newer than the one
//   before it; samples written between two reads are skipped.
#include <array>
#include <atomic>
#include <cstdint>
#include <type_traits>

namespace echosight {

template <class T>
class LatestValue {
  static_assert(std::is_trivially_copyable_v<T>, "samples are plain data");

 public:
  // --- writer ---
  // The buffer to fill; then publish().
  T& buffer() noexcept { return slots_[write_]; }
  void publish() noexcept {
    const std::uint8_t old =
        middle_.exchange(static_cast<std::uint8_t>(write_ | kFresh), std::memory_order_acq_rel);
    write_ = old & kIndex;
  }

  // --- reader ---
  // The newest sample published, or nullptr before the first. The pointer stays valid until
  // the next read().
  const T* read() noexcept {
    if (middle_.load(std::memory_order_acquire) & kFresh) {
      const std::uint8_t old =
          middle_.exchange(static_cast<std::uint8_t>(read_), std::memory_order_acq_rel);
      read_ = old & kIndex;
      have_ = true;
    }
    return have_ ? &slots_[read_] : nullptr;
  }

 private:
  static constexpr std::uint8_t kIndex = 3, kFresh = 4;
  std::array<T, 3> slots_{};
  std::uint8_t write_ = 0;               // writer's buffer
  std::atomic<std::uint8_t> middle_{1};  // index of the middle buffer, | kFresh when unread
  std::uint8_t read_ = 2;                // reader's buffer
  bool have_ = false;
};

}  // namespace echosight
