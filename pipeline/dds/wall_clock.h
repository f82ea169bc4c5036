#pragma once
// WallClock: converts the process time base (CLOCK_MONOTONIC ns) to wall time for the stamps we
// publish. ROS 2 stamps are wall time (CLOCK_REALTIME), and the glasses compare them with their
// own wall clock, so both machines must run NTP/chrony or PTP for latency figures to be true
// (on one host the figures are exact). The offset is sampled once, so a wall-clock step while
// running does not reorder stamps.
#include <time.h>

#include "pipeline/runtime/clock.h"
#include "ros2_types.h"

namespace echosight::dds {

inline TimeNs realtime_ns() noexcept {
  timespec ts{};
  clock_gettime(CLOCK_REALTIME, &ts);
  return static_cast<TimeNs>(ts.tv_sec) * kNsPerSecond + ts.tv_nsec;
}

class WallClock {
 public:
  WallClock() noexcept : offset_(realtime_ns() - monotonic_ns()) {}
  TimeNs to_wall(TimeNs monotonic) const noexcept { return monotonic + offset_; }

 private:
  TimeNs offset_;
};

inline void set_ros_time(TimeNs wall_ns, builtin_interfaces_msg_dds__Time_* t) noexcept {
  t->sec = static_cast<std::int32_t>(wall_ns / kNsPerSecond);
  t->nanosec = static_cast<std::uint32_t>(wall_ns % kNsPerSecond);
}
inline TimeNs from_ros_time(const builtin_interfaces_msg_dds__Time_& t) noexcept {
  return static_cast<TimeNs>(t.sec) * kNsPerSecond + t.nanosec;
}

}  // namespace echosight::dds
