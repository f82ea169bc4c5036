#pragma once
// Doorbell: lets an idle stage sleep in the kernel until a producer has pushed something.
//
// Contract: any thread may ring(); one consumer thread calls token() then wait(token, timeout).
// ring() costs one atomic add, plus a futex wake only while the consumer is asleep, so producers
// never block and nothing allocates. Waits are bounded so stop requests are noticed.
#include <linux/futex.h>
#include <sys/syscall.h>
#include <unistd.h>

#include <atomic>
#include <climits>
#include <cstdint>
#include <ctime>

#include "pipeline/runtime/clock.h"

namespace echosight {

class Doorbell {
 public:
  void ring() noexcept {
    seq_.fetch_add(1, std::memory_order_seq_cst);
    if (sleepers_.load(std::memory_order_seq_cst) != 0) {
      syscall(SYS_futex, reinterpret_cast<std::uint32_t*>(&seq_), FUTEX_WAKE_PRIVATE, INT_MAX,
              nullptr, nullptr, 0);
    }
  }
  // Read before checking the inputs; a ring() after this makes the wait return at once.
  std::uint32_t token() const noexcept { return seq_.load(std::memory_order_seq_cst); }
  void wait(std::uint32_t token, TimeNs timeout_ns) noexcept {
    sleepers_.fetch_add(1, std::memory_order_seq_cst);
    if (seq_.load(std::memory_order_seq_cst) == token) {
      timespec ts{static_cast<time_t>(timeout_ns / kNsPerSecond),
                  static_cast<long>(timeout_ns % kNsPerSecond)};
      syscall(SYS_futex, reinterpret_cast<std::uint32_t*>(&seq_), FUTEX_WAIT_PRIVATE, token, &ts,
              nullptr, 0);
    }
    sleepers_.fetch_sub(1, std::memory_order_seq_cst);
  }

 private:
  static_assert(sizeof(std::atomic<std::uint32_t>) == sizeof(std::uint32_t), "futex word");
  std::atomic<std::uint32_t> seq_{0};
  std::atomic<std::uint32_t> sleepers_{0};
};

}  // namespace echosight
