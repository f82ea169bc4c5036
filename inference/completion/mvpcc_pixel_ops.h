#pragma once
// The completion kernel's per-pixel channel loops (everything but the GEMMs): the transposed
// convolutions' tap gather, instance-norm moments and the folded affine + activation. The
// project is built for baseline x86-64, where these run 4-wide; on a CPU with AVX2 + FMA
// (checked at run time, as kernel/packed_gemm.h does) they run 8-wide, which matters as
// their passes over the full-resolution activations took a fifth of the kernel's time.
// Both variants give the same values up to float rounding order (FMA) and are tested
// against each other (tests/completion/mvpcc_pixel_ops_test.cpp).
// Layout: pixel p's c channels at x + p * stride (a channel slot of a wider buffer).
// Contract: every function is noexcept, allocates nothing, takes no locks.
#include <cstddef>

namespace echosight::completion {

struct MvpccPixelOps {
  // x = max(y, slope y), y = x scale + offset, for each of `pixels` pixels (slope 0: ReLU).
  void (*affine_act)(float* x, std::ptrdiff_t pixels, std::ptrdiff_t stride, const float* scale,
                     const float* offset, float slope, int c) noexcept;
  // s += x, q += x^2 over `pixels` pixels, per channel (float partials: the caller keeps the
  // pixel count small and sums them in double).
  void (*add_moments)(const float* x, std::ptrdiff_t pixels, std::ptrdiff_t stride, int c, float* s,
                      float* q) noexcept;
  // One output row of a transposed conv 4x4 stride 2 pad 1 from its input rows' tap products
  // (16 c floats an input pixel, tap (ky 4 + kx) c + co): the `ny` (1 or 2) input rows in
  // rows[], their ky in ky[], `width` input pixels a row; output pixel ox at
  // out + ox * stride (2 width of them), s += out, q += out^2.
  void (*deconv_row)(const float* const* rows, const int* ky, int ny, int width, int c, float* out,
                     std::ptrdiff_t stride, float* s, float* q) noexcept;

  // One output row of the 3x3 pad 1 output conv to 3 channels, before its sigmoid:
  // out[ox 3 + co] = bias[co] + sum over ky, kx, ci of w[co 9 cin + (ky 3 + kx) cin + ci]
  // in[ky][(ox + kx - 1) cin + ci], in[ky] the input row oy + ky - 1 (`width` pixels of cin
  // channels each, no gaps), a row of zeros above or below the image (the padding: no
  // branches in the loop).
  void (*conv3x3_rgb_row)(const float* const* in, int width, int cin, const float* w,
                          const float* bias, float* out) noexcept;

  // x = 1 / (1 + exp(-x)) for n floats (the output's sigmoid).
  void (*sigmoid)(float* x, std::ptrdiff_t n) noexcept;

  static MvpccPixelOps portable() noexcept;
  // AVX2 + FMA where the CPU has them, else portable().
  static MvpccPixelOps best() noexcept;
};

}  // namespace echosight::completion
