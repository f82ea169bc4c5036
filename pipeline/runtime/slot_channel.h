#pragma once
// SlotChannel<T>: preallocated messages handed from one thread to another by index (FramePool's
// pattern for any message type, however large): the producer fills a free slot in place and
// sends it; the consumer reads it in place and releases it back.
//
// Contract
// - Every slot is constructed once, with its buffers, by the owner before either side starts
//   (slots(): size them there); nothing allocates afterwards.
// - One producer thread calls acquire / send / close; one consumer thread calls receive /
//   release / drained. Two SPSC rings of slot indices carry them: full (producer -> consumer)
//   and free (consumer -> producer), so neither side ever waits on the other.
// - acquire() returns nullptr while every slot is in flight (the consumer is behind): the
//   producer counts that and goes on, it never waits.
#include <cstdint>
#include <vector>

#include "pipeline/runtime/spsc_ring.h"

namespace echosight {

template <class T>
class SlotChannel {
 public:
  explicit SlotChannel(std::uint32_t slots) : slots_(slots), full_(slots), free_(slots) {
    for (std::uint32_t i = 0; i < slots; ++i) (void)free_.try_push(i);
  }
  // Before start: the consumer's doorbell, rung on send() and close().
  void attach_consumer(Doorbell* bell) noexcept { full_.attach(bell, nullptr); }
  std::vector<T>& slots() noexcept { return slots_; }

  // --- producer ---
  [[nodiscard]] T* acquire() noexcept {
    const std::uint32_t* i = free_.front();
    if (!i) return nullptr;
    held_ = *i;
    free_.pop();
    return &slots_[held_];
  }
  // The slot acquire() returned. The full ring has room for every slot, so this cannot fail.
  void send() noexcept { (void)full_.try_push(held_); }
  void close() noexcept { full_.close(); }

  // --- consumer ---
  [[nodiscard]] const T* receive() noexcept {
    const std::uint32_t* i = full_.front();
    return i ? &slots_[*i] : nullptr;
  }
  // The slot receive() returned, back to the producer.
  void release() noexcept {
    const std::uint32_t i = *full_.front();
    full_.pop();
    (void)free_.try_push(i);
  }
  [[nodiscard]] bool drained() noexcept { return full_.drained(); }

 private:
  std::vector<T> slots_;
  SpscRing<std::uint32_t> full_, free_;
  std::uint32_t held_ = 0;  // producer side only
};

}  // namespace echosight
