#pragma once
// EchoFilter: the paper's rule, per beam keep only the first strong echo.
//
// Per frame: sample the fan on a polar grid (beams x range samples) through a look-up table of
// bilinear taps built once at construction; per beam walk outwards from the near-field blanking
// distance applying time-gain compensation and a causal box smoothing along range; an echo
// starts where the smoothed signal stays above the threshold for min_run samples; the echo's
// range is the (parabola-refined) peak of that run. Everything after it on the beam
// (reverberation, the tank bottom behind a target) is ignored.
// The threshold is max(threshold_abs, median + noise_k * sigma) with median / sigma (from the
// MAD) estimated per frame on a sparse subset of the polar grid, so it follows the gain knob.
//
// Where the CPU has AVX2 (and without extra TGC) the beams are walked eight at a time
// (echo_walk_avx2.h), with the same integer arithmetic and so the same echoes bit for bit as
// the scalar walk (EchoFilter.EightBeamWalkMatchesTheScalarOne).
//
// Contract: construction allocates the LUT and scratch (may throw std::invalid_argument naming
// the bad parameter). process() is const-free but allocation-free, noexcept, and may be called
// from one thread at a time.
#include <cstdint>
#include <memory>
#include <string>

#include "pipeline/echo/echo_filter_params.h"
#include "pipeline/echo/echo_walk_avx2.h"
#include "pipeline/geometry/fan_geometry.h"
#include "pipeline/messages/echo_batch_msg.h"

namespace echosight {

struct EchoFrameStats {
  float median = 0;  // noise estimate of this frame (grey, after TGC)
  float sigma = 0;
  float threshold = 0;  // threshold actually used
  std::uint32_t echoes = 0;
  std::uint32_t looked_past = 0;  // first echoes replaced by a brighter one behind (shadow cue)
};

class EchoFilter {
 public:
  // allow_simd: the eight-beam AVX2 walk where the CPU has it (the same echoes bit for bit;
  // false: the scalar walk, for the tests that compare the two).
  EchoFilter(const FanGeometry& fan, const EchoFilterParams& params, bool allow_simd = true);
  ~EchoFilter();

  // image: fan.image_width * fan.image_height grey bytes, row-major, no padding.
  // Writes up to beams() echoes into out (beam order) and returns how many.
  std::uint32_t process(const std::uint8_t* image, Echo* out, EchoFrameStats* stats) noexcept;

  int beams() const { return params_.beams; }
  int samples() const { return params_.samples; }
  const FanGeometry& fan() const { return fan_; }
  bool uses_simd() const { return use_avx2_; }
  const EchoFilterParams& params() const { return params_; }
  double range_px_of_sample(double s) const { return r0_ + s * dr_; }
  // The part of beam b the walk searches, as ranges along the beam (pixels, as Echo::range_px):
  // from the first sample after near-field blanking inside the fan to the last inside it.
  // False when no sample of the beam lies inside (the beam measures nothing).
  bool beam_search_range_px(int b, float* r_start, float* r_end) const;

  static constexpr std::uint32_t kOutside = ~0u;  // tap of a polar sample outside the fan

 private:
  static constexpr std::int32_t kMaxQ8 = 255 * 256;
  static constexpr int kPrefetchAhead = 12;  // taps; ~ the L3 latency over the per-sample cost
  std::int32_t value_q16(const std::uint8_t* image, const std::uint32_t* row, int s,
                         int stride) const noexcept;
  // One beam (its taps `row`): fills line_ up to the first echo and returns that echo's peak
  // sample, or -1. kTgc: apply gain_q12_; kW > 0: the smoothing window (else params_').
  template <bool kTgc, int kW>
  int first_echo_peak(const std::uint8_t* image, const std::uint32_t* row,
                      std::int32_t thr_sum) const noexcept;
  // The next echo on a beam after the run holding sample `after` has ended: its peak sample
  // (line_ holds the box sums from `after` on), or -1.
  int next_echo_peak(const std::uint8_t* image, const std::uint32_t* row, int after,
                     std::int32_t thr_sum) const noexcept;

  FanGeometry fan_;
  EchoFilterParams params_;
  double r0_ = 0, dr_ = 0;
  int first_sample_ = 0;                      // after near-field blanking
  int stride_ = 0;                            // image row stride
  std::unique_ptr<std::uint32_t[]> taps_;     // beams * samples, packed (see echo_filter.cpp)
  std::unique_ptr<std::int32_t[]> gain_q12_;  // samples, linear TGC gain * 4096
  bool has_tgc_ = false;
  std::unique_ptr<float[]> angles_;             // beams
  std::unique_ptr<std::uint32_t[]> hist_;       // 256 bins, noise estimate
  std::unique_ptr<std::int32_t[]> line_;        // samples, one beam's box sums (grey * 256 * w)
  std::unique_ptr<std::int32_t[]> first_peak_;  // beams: each emitted echo's peak sample
  bool use_avx2_ = false;
  int padded_beams_ = 0;                             // beams rounded up to the lanes
  std::unique_ptr<std::uint32_t[]> taps_by_sample_;  // [sample][padded beam] (AVX2 walk)
  std::unique_ptr<std::int32_t[]> line8_;            // [sample][lane] box sums (AVX2 walk)
  echo_simd::BeamGroupWalk walk_;  // its tables and shape; image and threshold set per frame
};

}  // namespace echosight
