#include "inference/completion/mvpcc_pixel_ops.h"

#include <Eigen/Core>
#include <algorithm>

#include "inference/kernel/packed_gemm.h"

#if defined(__x86_64__) || defined(__i386__)
#include <immintrin.h>
#define ECHOSIGHT_PIXEL_OPS_X86 1
#endif

namespace echosight::completion {

namespace {

using Index = std::ptrdiff_t;

// Portable: blocks of 4 channels (fixed-size Eigen arrays, one SSE packet each) with a scalar
// tail; a dynamic-size Map per pixel costs more in loop set-up than its 16 to 64 channels take.
struct PixelLoopsSse {
  using A4 = Eigen::Array4f;
  using Map4 = Eigen::Map<A4>;
  using CMap4 = Eigen::Map<const A4>;

  template <int NT>
  static inline void sum_taps(const float* const* t, int c, float* out, float* s,
                              float* q) noexcept {
    int i = 0;
    for (; i + 4 <= c; i += 4) {
      A4 v = CMap4(t[0] + i);
      for (int k = 1; k < NT; ++k) v += CMap4(t[k] + i);
      Map4(out + i) = v;
      Map4(s + i) += v;
      Map4(q + i) += v * v;
    }
    for (; i < c; ++i) {
      float v = t[0][i];
      for (int k = 1; k < NT; ++k) v += t[k][i];
      out[i] = v;
      s[i] += v;
      q[i] += v * v;
    }
  }

  static inline void affine_act(float* x, const float* scale, const float* offset, float slope,
                                int c) noexcept {
    int i = 0;
    for (; i + 4 <= c; i += 4) {
      Map4 v(x + i);
      const A4 y = v * CMap4(scale + i) + CMap4(offset + i);
      v = y.max(slope * y);
    }
    for (; i < c; ++i) {
      const float y = x[i] * scale[i] + offset[i];
      x[i] = std::max(y, slope * y);
    }
  }

  static inline void add_moments(const float* x, int c, float* s, float* q) noexcept {
    int i = 0;
    for (; i + 4 <= c; i += 4) {
      const A4 v = CMap4(x + i);
      Map4(s + i) += v;
      Map4(q + i) += v * v;
    }
    for (; i < c; ++i) {
      s[i] += x[i];
      q[i] += x[i] * x[i];
    }
  }
};

#ifdef ECHOSIGHT_PIXEL_OPS_X86
#define ECHOSIGHT_AVX2 __attribute__((target("avx2,fma")))
// AVX2: blocks of 8 channels, then PixelLoopsSse's loops for the rest.
struct PixelLoopsAvx2 {
  template <int NT>
  ECHOSIGHT_AVX2 static inline void sum_taps(const float* const* t, int c, float* out, float* s,
                                             float* q) noexcept {
    int i = 0;
    for (; i + 8 <= c; i += 8) {
      __m256 v = _mm256_loadu_ps(t[0] + i);
      for (int k = 1; k < NT; ++k) v = _mm256_add_ps(v, _mm256_loadu_ps(t[k] + i));
      _mm256_storeu_ps(out + i, v);
      _mm256_storeu_ps(s + i, _mm256_add_ps(_mm256_loadu_ps(s + i), v));
      _mm256_storeu_ps(q + i, _mm256_fmadd_ps(v, v, _mm256_loadu_ps(q + i)));
    }
    if (i < c) {
      const float* rest[4];
      for (int k = 0; k < NT; ++k) rest[k] = t[k] + i;
      PixelLoopsSse::sum_taps<NT>(rest, c - i, out + i, s + i, q + i);
    }
  }

  ECHOSIGHT_AVX2 static inline void affine_act(float* x, const float* scale, const float* offset,
                                               float slope, int c) noexcept {
    int i = 0;
    const __m256 sl = _mm256_set1_ps(slope);
    for (; i + 8 <= c; i += 8) {
      const __m256 y = _mm256_fmadd_ps(_mm256_loadu_ps(x + i), _mm256_loadu_ps(scale + i),
                                       _mm256_loadu_ps(offset + i));
      _mm256_storeu_ps(x + i, _mm256_max_ps(y, _mm256_mul_ps(sl, y)));
    }
    if (i < c) PixelLoopsSse::affine_act(x + i, scale + i, offset + i, slope, c - i);
  }

  ECHOSIGHT_AVX2 static inline void add_moments(const float* x, int c, float* s,
                                                float* q) noexcept {
    int i = 0;
    for (; i + 8 <= c; i += 8) {
      const __m256 v = _mm256_loadu_ps(x + i);
      _mm256_storeu_ps(s + i, _mm256_add_ps(_mm256_loadu_ps(s + i), v));
      _mm256_storeu_ps(q + i, _mm256_fmadd_ps(v, v, _mm256_loadu_ps(q + i)));
    }
    if (i < c) PixelLoopsSse::add_moments(x + i, c - i, s + i, q + i);
  }
};
#endif

// The loops over pixels, once per variant: always_inline so that each variant's entry points
// below compile them with that variant's instruction set.
template <class Ops>
__attribute__((always_inline)) inline void affine_act_loop(float* x, Index pixels, Index stride,
                                                           const float* scale, const float* offset,
                                                           float slope, int c) noexcept {
  for (Index p = 0; p < pixels; ++p) Ops::affine_act(x + p * stride, scale, offset, slope, c);
}

template <class Ops>
__attribute__((always_inline)) inline void add_moments_loop(const float* x, Index pixels,
                                                            Index stride, int c, float* s,
                                                            float* q) noexcept {
  for (Index p = 0; p < pixels; ++p) Ops::add_moments(x + p * stride, c, s, q);
}

// Along x: output column 2 n takes (kx 1, ix n) and (kx 3, ix n - 1), column 2 n + 1 takes
// (kx 2, ix n) and (kx 0, ix n + 1); only the first and the last column lose one.
template <class Ops>
__attribute__((always_inline)) inline void deconv_row_loop(const float* const* rows, const int* ky,
                                                           int ny, int width, int c, float* out,
                                                           Index stride, float* s,
                                                           float* q) noexcept {
  const Index pix_floats = Index(16) * c;
  auto emit = [&](int ox, const float* const* t, int nt) {
    float* o = out + Index(ox) * stride;
    if (nt == 4)
      Ops::template sum_taps<4>(t, c, o, s, q);
    else if (nt == 2)
      Ops::template sum_taps<2>(t, c, o, s, q);
    else
      Ops::template sum_taps<1>(t, c, o, s, q);
  };
  for (int n = 0; n < width; ++n) {
    const float* t[4];
    int nt = 0;
    for (int a = 0; a < ny; ++a) {
      const float* r = rows[a] + n * pix_floats + ky[a] * 4 * c;
      t[nt++] = r + c;
      if (n > 0) t[nt++] = r - pix_floats + 3 * c;
    }
    emit(2 * n, t, nt);
    nt = 0;
    for (int a = 0; a < ny; ++a) {
      const float* r = rows[a] + n * pix_floats + ky[a] * 4 * c;
      t[nt++] = r + 2 * c;
      if (n + 1 < width) t[nt++] = r + pix_floats;
    }
    emit(2 * n + 1, t, nt);
  }
}

// Output pixel ox of conv3x3_rgb_row, any cin: the three kx of a row are one contiguous run
// of the input row when the pixel is not on the image's edge.
inline void conv3x3_rgb_pixel(const float* const* in, int width, int cin, const float* w,
                              const float* bias, int ox, float* out) noexcept {
  using CVec = Eigen::Map<const Eigen::VectorXf>;
  const int kx0 = ox == 0 ? 1 : 0, kx1 = ox == width - 1 ? 2 : 3;
  const Index run = Index(kx1 - kx0) * cin;
  for (int co = 0; co < 3; ++co) {
    float acc = bias[co];
    for (int ky = 0; ky < 3; ++ky)
      acc += CVec(in[ky] + Index(ox + kx0 - 1) * cin, run)
                 .dot(CVec(w + Index(co) * 9 * cin + Index(ky * 3 + kx0) * cin, run));
    out[Index(ox) * 3 + co] = acc;
  }
}

void conv3x3_rgb_row_sse(const float* const* in, int width, int cin, const float* w,
                         const float* bias, float* out) noexcept {
  for (int ox = 0; ox < width; ++ox) conv3x3_rgb_pixel(in, width, cin, w, bias, ox, out);
}

void sigmoid_sse(float* x, Index n) noexcept {
  Eigen::Map<Eigen::ArrayXf> a(x, n);
  a = a.logistic();
}

void affine_act_sse(float* x, Index pixels, Index stride, const float* scale, const float* offset,
                    float slope, int c) noexcept {
  affine_act_loop<PixelLoopsSse>(x, pixels, stride, scale, offset, slope, c);
}
void add_moments_sse(const float* x, Index pixels, Index stride, int c, float* s,
                     float* q) noexcept {
  add_moments_loop<PixelLoopsSse>(x, pixels, stride, c, s, q);
}
void deconv_row_sse(const float* const* rows, const int* ky, int ny, int width, int c, float* out,
                    Index stride, float* s, float* q) noexcept {
  deconv_row_loop<PixelLoopsSse>(rows, ky, ny, width, c, out, stride, s, q);
}

#ifdef ECHOSIGHT_PIXEL_OPS_X86
// Four interior output pixels ox .. ox + 3 (1 <= ox, ox + 3 <= width - 2) at a time: each
// weight packet loaded once for the four, 12 accumulators. CIN: cin when known at compile time
// (the loops then unroll fully and the accumulators never leave registers), else 0 and cin,
// a multiple of 8, at run time.
template <int CIN>
ECHOSIGHT_AVX2 inline void conv3x3_rgb_quad(const float* const* in, int cin_rt, const float* w,
                                            const float* bias, int ox, float* out) noexcept {
  const Index cin = CIN > 0 ? CIN : cin_rt;
  const Index run = 3 * cin, plane = 9 * cin;
  __m256 acc[4][3];
#pragma GCC unroll 4
  for (int p = 0; p < 4; ++p)
#pragma GCC unroll 3
    for (int co = 0; co < 3; ++co) acc[p][co] = _mm256_setzero_ps();
#pragma GCC unroll 3
  for (int ky = 0; ky < 3; ++ky) {
    const float* d = in[ky] + (ox - 1) * cin;
    const float* wk = w + ky * run;
#pragma GCC unroll 6
    for (Index j = 0; j < run; j += 8) {
      const __m256 w0 = _mm256_loadu_ps(wk + j), w1 = _mm256_loadu_ps(wk + plane + j),
                   w2 = _mm256_loadu_ps(wk + 2 * plane + j);
#pragma GCC unroll 4
      for (int p = 0; p < 4; ++p) {
        const __m256 x = _mm256_loadu_ps(d + p * cin + j);
        acc[p][0] = _mm256_fmadd_ps(x, w0, acc[p][0]);
        acc[p][1] = _mm256_fmadd_ps(x, w1, acc[p][1]);
        acc[p][2] = _mm256_fmadd_ps(x, w2, acc[p][2]);
      }
    }
  }
  const __m128 b = _mm_setr_ps(bias[0], bias[1], bias[2], 0.0f);
#pragma GCC unroll 4
  for (int p = 0; p < 4; ++p) {
    // Horizontal sums of the three accumulators into lanes 0, 1, 2.
    const __m256 h01 = _mm256_hadd_ps(acc[p][0], acc[p][1]);
    const __m256 h2 = _mm256_hadd_ps(acc[p][2], _mm256_setzero_ps());
    const __m256 h = _mm256_hadd_ps(h01, h2);
    const __m128 sum =
        _mm_add_ps(_mm_add_ps(_mm256_castps256_ps128(h), _mm256_extractf128_ps(h, 1)), b);
    // A whole packet: its 4th lane lands on the next pixel's first value, written after.
    _mm_storeu_ps(out + (ox + p) * 3, sum);
  }
}

ECHOSIGHT_AVX2 void conv3x3_rgb_row_avx2(const float* const* in, int width, int cin, const float* w,
                                         const float* bias, float* out) noexcept {
  if (cin % 8 != 0 || width < 6) return conv3x3_rgb_row_sse(in, width, cin, w, bias, out);
  int ox = 1;
  if (cin == 16)  // the shipped cpu size's base width
    for (; ox + 3 <= width - 2; ox += 4) conv3x3_rgb_quad<16>(in, cin, w, bias, ox, out);
  else
    for (; ox + 3 <= width - 2; ox += 4) conv3x3_rgb_quad<0>(in, cin, w, bias, ox, out);
  for (; ox < width - 1; ++ox) conv3x3_rgb_pixel(in, width, cin, w, bias, ox, out);
  // The edges last: the quads' 4th lanes may have written into pixel width - 1.
  conv3x3_rgb_pixel(in, width, cin, w, bias, 0, out);
  conv3x3_rgb_pixel(in, width, cin, w, bias, width - 1, out);
}

// exp(x) for 8 floats: Cephes' expf (range reduction by ln 2 in two parts, a degree-5
// polynomial, 2^n through the exponent bits), within 2 ulp over [-87, 88].
ECHOSIGHT_AVX2 inline __m256 exp_avx2(__m256 x) noexcept {
  x = _mm256_min_ps(_mm256_max_ps(x, _mm256_set1_ps(-87.3f)), _mm256_set1_ps(88.3f));
  const __m256 fx = _mm256_floor_ps(
      _mm256_fmadd_ps(x, _mm256_set1_ps(1.44269504088896341f), _mm256_set1_ps(0.5f)));
  x = _mm256_fnmadd_ps(fx, _mm256_set1_ps(0.693359375f), x);
  x = _mm256_fnmadd_ps(fx, _mm256_set1_ps(-2.12194440e-4f), x);
  __m256 y = _mm256_set1_ps(1.9875691500e-4f);
  y = _mm256_fmadd_ps(y, x, _mm256_set1_ps(1.3981999507e-3f));
  y = _mm256_fmadd_ps(y, x, _mm256_set1_ps(8.3334519073e-3f));
  y = _mm256_fmadd_ps(y, x, _mm256_set1_ps(4.1665795894e-2f));
  y = _mm256_fmadd_ps(y, x, _mm256_set1_ps(1.6666665459e-1f));
  y = _mm256_fmadd_ps(y, x, _mm256_set1_ps(5.0000001201e-1f));
  y = _mm256_fmadd_ps(y, _mm256_mul_ps(x, x), _mm256_add_ps(x, _mm256_set1_ps(1.0f)));
  const __m256i n =
      _mm256_slli_epi32(_mm256_add_epi32(_mm256_cvttps_epi32(fx), _mm256_set1_epi32(127)), 23);
  return _mm256_mul_ps(y, _mm256_castsi256_ps(n));
}

ECHOSIGHT_AVX2 void sigmoid_avx2(float* x, Index n) noexcept {
  const __m256 one = _mm256_set1_ps(1.0f);
  Index i = 0;
  for (; i + 8 <= n; i += 8) {
    const __m256 e = exp_avx2(_mm256_sub_ps(_mm256_setzero_ps(), _mm256_loadu_ps(x + i)));
    _mm256_storeu_ps(x + i, _mm256_div_ps(one, _mm256_add_ps(one, e)));
  }
  if (i < n) sigmoid_sse(x + i, n - i);
}

ECHOSIGHT_AVX2 void affine_act_avx2(float* x, Index pixels, Index stride, const float* scale,
                                    const float* offset, float slope, int c) noexcept {
  affine_act_loop<PixelLoopsAvx2>(x, pixels, stride, scale, offset, slope, c);
}
ECHOSIGHT_AVX2 void add_moments_avx2(const float* x, Index pixels, Index stride, int c, float* s,
                                     float* q) noexcept {
  add_moments_loop<PixelLoopsAvx2>(x, pixels, stride, c, s, q);
}
ECHOSIGHT_AVX2 void deconv_row_avx2(const float* const* rows, const int* ky, int ny, int width,
                                    int c, float* out, Index stride, float* s, float* q) noexcept {
  deconv_row_loop<PixelLoopsAvx2>(rows, ky, ny, width, c, out, stride, s, q);
}
#endif

}  // namespace

MvpccPixelOps MvpccPixelOps::portable() noexcept {
  return {affine_act_sse, add_moments_sse, deconv_row_sse, conv3x3_rgb_row_sse, sigmoid_sse};
}

MvpccPixelOps MvpccPixelOps::best() noexcept {
#ifdef ECHOSIGHT_PIXEL_OPS_X86
  if (PackedGemm::cpu_has_avx2_fma())
    return {affine_act_avx2, add_moments_avx2, deconv_row_avx2, conv3x3_rgb_row_avx2, sigmoid_avx2};
#endif
  return portable();
}

}  // namespace echosight::completion
