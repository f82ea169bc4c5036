#pragma once
// Counter-based random numbers for the simulator: every draw is a pure function of
// (seed, stream, index...), so a frame or a pose comes out the same whatever thread renders it
// and in whatever order, and the same seed gives byte-identical runs.
// Header-only, allocation-free, thread-safe (no state).
#include <cmath>
#include <cstdint>

namespace echosight::sim_random {

// SplitMix64 finaliser (Steele, Lea, Flood 2014): a bijective 64-bit mix, passes BigCrush when
// fed a counter.
constexpr std::uint64_t mix64(std::uint64_t z) noexcept {
  z += 0x9e3779b97f4a7c15ULL;
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
  return z ^ (z >> 31);
}

constexpr std::uint64_t hash(std::uint64_t a, std::uint64_t b) noexcept {
  return mix64(a ^ mix64(b + 0x632be59bd9b4e019ULL));
}
constexpr std::uint64_t hash(std::uint64_t a, std::uint64_t b, std::uint64_t c) noexcept {
  return hash(hash(a, b), c);
}
constexpr std::uint64_t hash(std::uint64_t a, std::uint64_t b, std::uint64_t c,
                             std::uint64_t d) noexcept {
  return hash(hash(hash(a, b), c), d);
}

// Uniform in (0, 1): 53 bits, never exactly 0 or 1.
inline double uniform(std::uint64_t h) noexcept {
  return (static_cast<double>(h >> 11) + 0.5) * (1.0 / 9007199254740992.0);
}
// Uniform in [-1, 1).
inline double symmetric(std::uint64_t h) noexcept { return 2.0 * uniform(h) - 1.0; }

// Standard normal from one 64-bit hash (Box-Muller on two 32-bit halves).
inline double gaussian(std::uint64_t h) noexcept {
  const double u1 = (static_cast<double>(h >> 32) + 0.5) * (1.0 / 4294967296.0);
  const double u2 = (static_cast<double>(h & 0xffffffffULL) + 0.5) * (1.0 / 4294967296.0);
  return std::sqrt(-2.0 * std::log(u1)) * std::cos(6.283185307179586 * u2);
}

// Stream tags, so different uses of one seed never share draws.
enum Stream : std::uint64_t {
  kBedLattice = 0x62656431,
  kSpeckle = 0x73706b6c,
  kPoseNoise = 0x706f7365,
  kStampJitter = 0x6a697474,
  kParticles = 0x70617274,  // water column (water_column.h)
  kBubbles = 0x62756262,
  kFish = 0x66697368,
};

// Standard normal quantile by bisection on erfc: for look-up tables built at construction.
inline double normal_quantile(double u) noexcept {
  double lo = -9, hi = 9;
  for (int i = 0; i < 80; ++i) {
    const double mid = 0.5 * (lo + hi);
    (0.5 * std::erfc(-mid / std::sqrt(2.0)) < u ? lo : hi) = mid;
  }
  return 0.5 * (lo + hi);
}

}  // namespace echosight::sim_random
