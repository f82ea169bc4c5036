#pragma once
// A small, fast, seeded generator for the bench inputs (xoshiro256+ seeded by SplitMix64).
#include <cmath>
#include <cstdint>

namespace echosight::bench {

class Rng {
 public:
  explicit Rng(std::uint64_t seed) noexcept {
    for (auto& v : s_) {
      seed += 0x9e3779b97f4a7c15ULL;
      std::uint64_t z = seed;
      z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
      z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
      v = z ^ (z >> 31);
    }
  }
  std::uint64_t next() noexcept {
    const std::uint64_t r = s_[0] + s_[3];
    const std::uint64_t t = s_[1] << 17;
    s_[2] ^= s_[0];
    s_[3] ^= s_[1];
    s_[1] ^= s_[2];
    s_[0] ^= s_[3];
    s_[2] ^= t;
    s_[3] = (s_[3] << 45) | (s_[3] >> 19);
    return r;
  }
  // Uniform in (0, 1).
  double uniform() noexcept { return (static_cast<double>(next() >> 11) + 0.5) * 0x1.0p-53; }
  // Standard normal (Box-Muller, one value per call).
  double gaussian() noexcept {
    return std::sqrt(-2.0 * std::log(uniform())) * std::cos(6.283185307179586 * uniform());
  }
  // Rayleigh with unit scale (fully developed speckle amplitude).
  double rayleigh() noexcept { return std::sqrt(-2.0 * std::log(uniform())); }

 private:
  std::uint64_t s_[4];
};

}  // namespace echosight::bench
