#pragma once
// The echo filter's beam walk (echo_filter.h) for eight neighbouring beams at once, in AVX2:
// the same integer arithmetic as the scalar walk lane by lane (bilinear taps in Q8, a causal
// box sum of `window` samples, the first run of at least `min_run` samples above `thr_sum`, its
// peak the first maximum of the run), so both give the same echoes bit for bit.
//
// Why: the scalar walk spends ~30 instructions a sample on one beam. Neighbouring beams at the
// same range sample lie within a few pixels of each other, so their taps sit side by side in a
// sample-major copy of the tap table (one vector load) and their pixels come in two gathers;
// the lanes then run together until every one of them has found its echo.
//
// Contract: no allocation, no locks, noexcept; call only where avx2_available(). Every inside
// tap's pixel offset must be at least 2 (the gathers read the 4 bytes ending at the block's
// right pixel, so they never read past a row's block); outside taps (kOutside) are masked out
// of the gathers and read as 0.
#include <cstdint>

namespace echosight::echo_simd {

constexpr int kLanes = 8;

struct BeamGroupWalk {
  const std::uint8_t* image = nullptr;
  const std::uint32_t* taps_by_sample = nullptr;  // [sample][beam], beams padded to lanes
  int padded_beams = 0;
  const std::uint32_t* taps_by_beam = nullptr;  // [beam][sample] (+ prefetch padding)
  int beams = 0;                                // real beams (for the prefetch rows)
  int first_sample = 0, samples = 0, window = 1, min_run = 1, stride = 0;
  int prefetch_ahead = 0;
  std::int32_t thr_sum = 0;
  std::int32_t* line = nullptr;  // [sample][lane]: the box sums, for the peak's neighbours
};

bool avx2_available() noexcept;

// Beams kLanes * group ... + kLanes - 1: peak[lane] = the sample of that beam's first echo's
// peak, or -1 for none; w.line holds each lane's box sums up to at least its peak + 1.
void first_echo_peaks_avx2(const BeamGroupWalk& w, int group, int peak[kLanes]) noexcept;

}  // namespace echosight::echo_simd
