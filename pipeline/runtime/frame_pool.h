#pragma once
// FramePool: the frame buffers, allocated once (slots x width x height grey bytes).
// A slot travels grabber -> synchronizer -> echo filter inside the messages and comes back on
// the free ring (producer: echo filter, the slot's last user; consumer: grabber). Holding a
// slot index is owning the buffer, so no two stages ever touch one buffer at the same time.
#include <cstdint>
#include <memory>

#include "pipeline/runtime/spsc_ring.h"

namespace echosight {

class FramePool {
 public:
  FramePool(std::uint32_t slots, int width, int height, Doorbell* grabber_bell,
            Doorbell* echo_filter_bell)
      : slots_(slots),
        bytes_per_frame_(static_cast<std::size_t>(width) * static_cast<std::size_t>(height)),
        data_(new std::uint8_t[bytes_per_frame_ * slots]),
        free_(slots, grabber_bell, echo_filter_bell) {
    for (std::uint32_t i = 0; i < slots; ++i) (void)free_.try_push(i);
  }
  std::uint8_t* slot(std::uint32_t i) noexcept { return data_.get() + bytes_per_frame_ * i; }
  const std::uint8_t* slot(std::uint32_t i) const noexcept {
    return data_.get() + bytes_per_frame_ * i;
  }
  SpscRing<std::uint32_t>& free_ring() noexcept { return free_; }
  std::uint32_t slots() const noexcept { return slots_; }
  std::size_t bytes_per_frame() const noexcept { return bytes_per_frame_; }

 private:
  std::uint32_t slots_;
  std::size_t bytes_per_frame_;
  std::unique_ptr<std::uint8_t[]> data_;
  SpscRing<std::uint32_t> free_;
};

}  // namespace echosight
