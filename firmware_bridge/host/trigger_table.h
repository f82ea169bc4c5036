#pragma once
// TriggerTable: frame-sync pulses (frame counter -> host time of the pulse) handed from the pose
// reader thread, which decodes them, to the grabber thread, which stamps frames with them.
// One writer, one reader, lock-free: a ring of the last kSlots pulses; a slot's counter is
// published after its time (release / acquire), and the reader re-checks it after reading.
// No standalone fences (ThreadSanitizer does not model them): the time is stored with release
// after the tag is cleared, so a reader whose acquire load sees a newer time also sees the
// cleared or newer tag on its re-check. On x86 these orders cost nothing over relaxed.
#include <atomic>
#include <cstdint>

#include "pipeline/runtime/clock.h"

namespace echosight::can {

class TriggerTable {
 public:
  static constexpr int kSlots = 1024;  // 34 s of video at 30 frames/s

  void put(std::uint64_t counter, TimeNs t_ns) noexcept {
    Slot& s = slots_[counter % kSlots];
    s.tag.store(0, std::memory_order_relaxed);
    s.t_ns.store(t_ns, std::memory_order_release);
    s.tag.store(counter + 1, std::memory_order_release);
    latest_tag_.store(counter + 1, std::memory_order_release);
    if (!has_first_.load(std::memory_order_relaxed)) {
      first_t_ns_.store(t_ns, std::memory_order_relaxed);
      first_counter_.store(counter, std::memory_order_relaxed);
      has_first_.store(true, std::memory_order_release);
    }
  }
  bool get(std::uint64_t counter, TimeNs* t_ns) const noexcept {
    const Slot& s = slots_[counter % kSlots];
    if (s.tag.load(std::memory_order_acquire) != counter + 1) return false;
    const TimeNs t = s.t_ns.load(std::memory_order_acquire);
    if (s.tag.load(std::memory_order_relaxed) != counter + 1) return false;
    *t_ns = t;
    return true;
  }
  // The pulse put last (the anchor for frames whose own pulse is late or lost: extrapolating
  // from it carries only the clock drift since then, not the error of the first, least
  // settled clock estimate). False if none, or if it was overwritten while being read.
  bool latest(std::uint64_t* counter, TimeNs* t_ns) const noexcept {
    const std::uint64_t tag = latest_tag_.load(std::memory_order_acquire);
    if (tag == 0) return false;
    *counter = tag - 1;
    return get(tag - 1, t_ns);
  }
  // The pulse whose time is nearest to t_ns among the last `depth` put (at most kSlots), or
  // false if there is none. For frames that carry no counter (a live capture): the pulse they
  // belong to is the one their arrival time, less the capture latency, lies nearest to.
  bool nearest(TimeNs t_ns, int depth, std::uint64_t* counter, TimeNs* pulse_ns) const noexcept {
    const std::uint64_t tag = latest_tag_.load(std::memory_order_acquire);
    if (tag == 0) return false;
    bool found = false;
    TimeNs best = 0;
    for (std::uint64_t c = tag - 1, n = 0; n < static_cast<std::uint64_t>(depth) && n < kSlots;
         ++n, --c) {
      TimeNs t;
      if (get(c, &t)) {
        const TimeNs d = t > t_ns ? t - t_ns : t_ns - t;
        if (!found || d < best) found = true, best = d, *counter = c, *pulse_ns = t;
        if (t < t_ns) break;  // older pulses are further away still
      }
      if (c == 0) break;
    }
    return found;
  }
  // The first pulse ever put (the anchor of the frame timeline).
  bool first(std::uint64_t* counter, TimeNs* t_ns) const noexcept {
    if (!has_first_.load(std::memory_order_acquire)) return false;
    *counter = first_counter_.load(std::memory_order_relaxed);
    *t_ns = first_t_ns_.load(std::memory_order_relaxed);
    return true;
  }

 private:
  struct Slot {
    std::atomic<std::uint64_t> tag{0};  // counter + 1; 0 = empty or being written
    std::atomic<TimeNs> t_ns{0};
  };
  Slot slots_[kSlots];
  std::atomic<std::uint64_t> latest_tag_{0};  // counter + 1 of the last put; 0 = none
  std::atomic<bool> has_first_{false};
  std::atomic<std::uint64_t> first_counter_{0};
  std::atomic<TimeNs> first_t_ns_{0};
};

}  // namespace echosight::can
