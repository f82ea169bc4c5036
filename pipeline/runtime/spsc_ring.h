#pragma once
// SpscRing<T>: bounded single-producer / single-consumer lock-free ring (after rigtorp's
// SPSCQueue).
//
// Contract
// - Storage is allocated once in the constructor (capacity rounded up to a power of two);
//   nothing allocates afterwards.
// - Exactly one producer thread calls try_push / claim / publish / close; exactly one consumer
//   thread calls front / pop. Both may call size(), closed() and high_water().
// - Producer-side calls ring the consumer's Doorbell (if one is attached) so an idle consumer
//   sleeps in the kernel instead of spinning.
// - close() tells the consumer that nothing more will come; it drains what is left.
#include <atomic>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <new>
#include <type_traits>

#include "pipeline/runtime/doorbell.h"

namespace echosight {

constexpr std::size_t kCacheLine = 64;

template <typename T>
class SpscRing {
  static_assert(std::is_trivially_copyable_v<T>, "ring messages are plain data");

 public:
  // consumer_bell is rung on push/close (data to read); producer_bell on pop (space to write).
  explicit SpscRing(std::size_t min_capacity, Doorbell* consumer_bell = nullptr,
                    Doorbell* producer_bell = nullptr)
      : capacity_(round_up_pow2(min_capacity < 1 ? 1 : min_capacity)),
        mask_(capacity_ - 1),
        slots_(new T[capacity_]),
        bell_(consumer_bell),
        producer_bell_(producer_bell) {}
  SpscRing(const SpscRing&) = delete;
  SpscRing& operator=(const SpscRing&) = delete;

  std::size_t capacity() const noexcept { return capacity_; }
  // Before either side starts: who to wake (stages and rings are built in either order).
  void attach(Doorbell* consumer_bell, Doorbell* producer_bell) noexcept {
    bell_ = consumer_bell;
    producer_bell_ = producer_bell;
  }

  // --- producer ---
  [[nodiscard]] bool try_push(const T& v) noexcept {
    T* slot = claim();
    if (slot == nullptr) return false;
    *slot = v;
    publish();
    return true;
  }
  // In-place construction for big messages: fill the returned slot, then publish().
  [[nodiscard]] T* claim() noexcept {
    const std::uint64_t w = write_.load(std::memory_order_relaxed);
    if (w - read_cache_ >= capacity_) {
      read_cache_ = read_.load(std::memory_order_acquire);
      if (w - read_cache_ >= capacity_) return nullptr;
    }
    return &slots_[w & mask_];
  }
  void publish() noexcept {
    const std::uint64_t w = write_.load(std::memory_order_relaxed) + 1;
    write_.store(w, std::memory_order_release);
    const std::uint64_t depth = w - read_.load(std::memory_order_acquire);
    if (depth > high_water_.load(std::memory_order_relaxed))
      high_water_.store(depth, std::memory_order_relaxed);
    if (bell_) bell_->ring();
  }
  void close() noexcept {
    closed_.store(true, std::memory_order_release);
    if (bell_) bell_->ring();
  }

  // --- consumer ---
  [[nodiscard]] T* front() noexcept {
    const std::uint64_t r = read_.load(std::memory_order_relaxed);
    if (r == write_cache_) {
      write_cache_ = write_.load(std::memory_order_acquire);
      if (r == write_cache_) return nullptr;
    }
    return &slots_[r & mask_];
  }
  void pop() noexcept {
    read_.store(read_.load(std::memory_order_relaxed) + 1, std::memory_order_release);
    if (producer_bell_) producer_bell_->ring();
  }
  // True once the producer closed the ring and everything in it was consumed.
  [[nodiscard]] bool drained() noexcept {
    if (!closed_.load(std::memory_order_acquire)) return false;
    return front() == nullptr;
  }

  // --- either side ---
  std::size_t size() const noexcept {
    return static_cast<std::size_t>(write_.load(std::memory_order_acquire) -
                                    read_.load(std::memory_order_acquire));
  }
  bool closed() const noexcept { return closed_.load(std::memory_order_acquire); }
  std::uint64_t high_water() const noexcept { return high_water_.load(std::memory_order_relaxed); }

 private:
  static std::size_t round_up_pow2(std::size_t v) {
    std::size_t p = 1;
    while (p < v) p <<= 1;
    return p;
  }

  const std::size_t capacity_;
  const std::size_t mask_;
  const std::unique_ptr<T[]> slots_;
  Doorbell* bell_;
  Doorbell* producer_bell_;
  // Producer's line: its index and its cached copy of the consumer's (saves a cross-core load
  // on every push while the ring is not near full).
  alignas(kCacheLine) std::atomic<std::uint64_t> write_{0};
  std::uint64_t read_cache_ = 0;
  std::atomic<std::uint64_t> high_water_{0};
  // Consumer's line, likewise.
  alignas(kCacheLine) std::atomic<std::uint64_t> read_{0};
  std::uint64_t write_cache_ = 0;
  // Written once at the end; its own line so it never shares with the hot indices.
  alignas(kCacheLine) std::atomic<bool> closed_{false};
};

}  // namespace echosight
