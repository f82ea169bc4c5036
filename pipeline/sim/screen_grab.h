#pragma once
// ScreenGrab: what reaches the daemon when a video grabber captures the scanner's display
// (SimGrabConfig, docs/simulator.md "Screen grab").
//
//  1. The scanner draws its display (fan, overlays) at scanner_scale display pixels per grabbed
//     pixel: a FanRenderer with that display scale.
//  2. The grabber resamples it to the grabbed size (the config's [fan] image size): an area
//     average over the display pixels each grabbed pixel covers (separable, precomputed spans),
//     as a VGA capture scaler does; scale 1 renders straight into the frame.
//  3. Frame faults (Simulation::frame_duplicated / frame_tear_row): a duplicated frame k shows
//     frame k - 1's picture again; a torn one shows frame k above the tear row and frame k - 1
//     from it down (the grabber read the buffer while the scanner was rewriting it).
//  4. Analog noise: N(0, analog_noise) grey levels on every pixel (the fan, the overlays and
//     the black surround, clipped to 0..255), keyed by (seed, frame index, pixel); only with
//     SimConfig::noise.
//
// Contract: construction allocates every buffer (may throw std::invalid_argument); grab() is
// noexcept, allocation-free, called by one thread at a time, and depends only on (config, k):
// no state is carried from one frame to the next (a torn frame renders frame k - 1 again).
#include <cstdint>
#include <memory>
#include <vector>

#include "pipeline/sim/fan_renderer.h"
#include "pipeline/sim/simulation.h"

namespace echosight {

class ScreenGrab {
 public:
  explicit ScreenGrab(std::shared_ptr<const Simulation> sim);

  int width() const { return w_; }  // the grabbed frame: the config's fan image size
  int height() const { return h_; }
  double scale() const { return scale_; }
  // Frame k as grabbed (the scene at Simulation::frame_time_ns(k)), width() * height() bytes.
  void grab(std::uint64_t k, std::uint8_t* dst) noexcept;
  // The display renderer (its truth, A-lines and overlay are in display pixels).
  const FanRenderer& renderer() const { return renderer_; }

 private:
  void compose(std::uint64_t k, std::uint8_t* dst) noexcept;  // render + resample, no noise
  void resample(const std::uint8_t* display, std::uint8_t* dst) noexcept;

  std::shared_ptr<const Simulation> sim_;
  FanRenderer renderer_;
  double scale_ = 1;
  int w_ = 0, h_ = 0, dw_ = 0, dh_ = 0;  // grabbed and display sizes
  double noise_sigma_ = 0;
  // Area-resampling spans per grabbed column / row: first display index, tap count, weights.
  static constexpr int kMaxTaps = 6;
  std::vector<int> col_first_, col_count_, row_first_, row_count_;
  std::vector<float> col_w_, row_w_;          // kMaxTaps per entry
  std::unique_ptr<std::uint8_t[]> display_;   // the scanner's display (scale > 1)
  std::unique_ptr<float[]> rows_;             // display rows resampled across (dh x w)
  std::unique_ptr<std::uint8_t[]> previous_;  // frame k - 1 for a torn frame
  float gauss_lut_[4096];
};

}  // namespace echosight
