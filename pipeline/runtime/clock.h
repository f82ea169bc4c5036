#pragma once
// The one time base of the process: CLOCK_MONOTONIC in int64 nanoseconds.
// Device clocks (capture drivers, bridge firmware, robot controllers) are converted to this
// base at the edge; wall time appears only when publishing.
#include <time.h>

#include <cstdint>

namespace echosight {

using TimeNs = std::int64_t;

inline TimeNs monotonic_ns() noexcept {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<TimeNs>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}

constexpr TimeNs kNsPerSecond = 1'000'000'000;
constexpr double seconds_from_ns(TimeNs ns) { return static_cast<double>(ns) * 1e-9; }
constexpr TimeNs ns_from_seconds(double s) { return static_cast<TimeNs>(s * 1e9); }

}  // namespace echosight
