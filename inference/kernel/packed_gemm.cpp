#include "kernel/packed_gemm.h"

#include <algorithm>
#include <cstdint>
#include <cstring>

#if defined(__x86_64__) || defined(__i386__)
#include <immintrin.h>
#define ECHOSIGHT_PACKED_GEMM_X86 1
#endif

namespace echosight {

namespace {

using Index = Eigen::Index;

// Micro-tile 16 x 6: two 8-float columns of A times six broadcast B values, 12 accumulators
// (of the 16 ymm registers), two FMAs per broadcast load. Blocks: kc of depth so a tile's six B
// columns (6 kc floats) stay in L1 while mc rows of packed A (mc kc floats, 128 KiB) stay in L2 for
// every tile of n.
constexpr Index kMr = 16, kNr = 6, kKc = 256, kMc = 128;
constexpr Index kAlignFloats = 8;  // packed A on a 32-byte boundary

#ifdef ECHOSIGHT_PACKED_GEMM_X86
// c (16 x NC, column j at c + j ldc) = or += a (kc x 16 packed, k-major) * b (column j at
// b[j]); NC < 6 for the last columns of n (loops over j fully unrolled: the accumulators stay
// in registers).
// bias (16 values or null) and relu: the epilogue, applied after the accumulation (only on
// the last depth block).
template <int NC>
__attribute__((target("avx2,fma"))) inline void micro_16xn(Index kc, const float* a,
                                                           const float* const* b, float* c,
                                                           Index ldc, bool accumulate,
                                                           const float* bias, bool relu) noexcept {
  __m256 lo[NC], hi[NC];
  const float* bj[NC];
#pragma GCC unroll 6
  for (int j = 0; j < NC; ++j) {
    lo[j] = _mm256_setzero_ps();
    hi[j] = _mm256_setzero_ps();
    bj[j] = b[j];
  }
  for (Index k = 0; k < kc; ++k, a += kMr) {
    const __m256 al = _mm256_load_ps(a), ah = _mm256_load_ps(a + 8);
#pragma GCC unroll 6
    for (int j = 0; j < NC; ++j) {
      const __m256 t = _mm256_broadcast_ss(bj[j] + k);
      lo[j] = _mm256_fmadd_ps(al, t, lo[j]);
      hi[j] = _mm256_fmadd_ps(ah, t, hi[j]);
    }
  }
  const __m256 bias_lo = bias ? _mm256_loadu_ps(bias) : _mm256_setzero_ps();
  const __m256 bias_hi = bias ? _mm256_loadu_ps(bias + 8) : _mm256_setzero_ps();
  const __m256 zero = _mm256_setzero_ps();
#pragma GCC unroll 6
  for (int j = 0; j < NC; ++j) {
    float* cj = c + j * ldc;
    if (accumulate) {
      lo[j] = _mm256_add_ps(_mm256_loadu_ps(cj), lo[j]);
      hi[j] = _mm256_add_ps(_mm256_loadu_ps(cj + 8), hi[j]);
    }
    if (bias) {
      lo[j] = _mm256_add_ps(lo[j], bias_lo);
      hi[j] = _mm256_add_ps(hi[j], bias_hi);
    }
    if (relu) {
      lo[j] = _mm256_max_ps(lo[j], zero);
      hi[j] = _mm256_max_ps(hi[j], zero);
    }
    _mm256_storeu_ps(cj, lo[j]);
    _mm256_storeu_ps(cj + 8, hi[j]);
  }
}

__attribute__((target("avx2,fma"))) inline void micro(Index nc, Index kc, const float* a,
                                                      const float* const* b, float* c, Index ldc,
                                                      bool accumulate, const float* bias,
                                                      bool relu) noexcept {
  switch (nc) {
    case 6:
      return micro_16xn<6>(kc, a, b, c, ldc, accumulate, bias, relu);
    case 5:
      return micro_16xn<5>(kc, a, b, c, ldc, accumulate, bias, relu);
    case 4:
      return micro_16xn<4>(kc, a, b, c, ldc, accumulate, bias, relu);
    case 3:
      return micro_16xn<3>(kc, a, b, c, ldc, accumulate, bias, relu);
    case 2:
      return micro_16xn<2>(kc, a, b, c, ldc, accumulate, bias, relu);
    default:
      return micro_16xn<1>(kc, a, b, c, ldc, accumulate, bias, relu);
  }
}

__attribute__((target("avx2,fma"))) void run_avx2(Index m, Index k, const float* packed, Index n,
                                                  const float* b, Index ldb, float* c, Index ldc,
                                                  bool accumulate, const float* bias,
                                                  bool relu) noexcept {
  const Index mp = (m + kMr - 1) / kMr * kMr;
  alignas(32) float edge[kMr * kNr];
  alignas(32) float edge_bias[kMr];
  for (Index k0 = 0; k0 < k; k0 += kKc) {
    const Index kb = std::min(kKc, k - k0);
    const bool acc = accumulate || k0 > 0;
    const bool last = k0 + kb >= k;  // the epilogue goes with the last depth block
    const bool ep_relu = last && relu;
    for (Index m0 = 0; m0 < mp; m0 += kMc) {
      const Index m1 = std::min(mp, m0 + kMc);
      for (Index j0 = 0; j0 < n; j0 += kNr) {
        const Index nb = std::min(kNr, n - j0);
        const float* cols[kNr];
        for (Index j = 0; j < nb; ++j) cols[j] = b + (j0 + j) * ldb + k0;
        for (Index p = m0; p < m1; p += kMr) {
          const float* a = packed + p * k + k0 * kMr;
          float* ct = c + j0 * ldc + p;
          const Index rows = std::min(kMr, m - p);
          const float* ep_bias = last && bias ? bias + p : nullptr;
          if (rows == kMr) {
            micro(nb, kb, a, cols, ct, ldc, acc, ep_bias, ep_relu);
            continue;
          }
          // The last rows when m is not a multiple of 16: the whole tile into `edge` (A's
          // padding rows are zero), then its valid rows, with the epilogue.
          micro(nb, kb, a, cols, edge, kMr, false, nullptr, false);
          for (Index i = 0; i < kMr; ++i) edge_bias[i] = ep_bias && i < rows ? ep_bias[i] : 0.0f;
          for (Index j = 0; j < nb; ++j)
            for (Index i = 0; i < rows; ++i) {
              const float v = (acc ? ct[j * ldc + i] : 0.0f) + edge[j * kMr + i] + edge_bias[i];
              ct[j * ldc + i] = ep_relu ? std::max(v, 0.0f) : v;
            }
        }
      }
    }
  }
}

// c (16 x NC) = a (nseg ks x 16 packed, k-major) * b, column j of b the nseg runs of ks floats
// at run[j nseg + t]: the accumulators stay in registers across the runs.
template <int NC>
__attribute__((target("avx2,fma"))) inline void micro_16xn_runs(int nseg, Index ks, const float* a,
                                                                const float* const* run, float* c,
                                                                Index ldc) noexcept {
  __m256 lo[NC], hi[NC];
#pragma GCC unroll 6
  for (int j = 0; j < NC; ++j) {
    lo[j] = _mm256_setzero_ps();
    hi[j] = _mm256_setzero_ps();
  }
  for (int t = 0; t < nseg; ++t) {
    const float* bj[NC];
#pragma GCC unroll 6
    for (int j = 0; j < NC; ++j) bj[j] = run[j * nseg + t];
    for (Index k = 0; k < ks; ++k, a += kMr) {
      const __m256 al = _mm256_load_ps(a), ah = _mm256_load_ps(a + 8);
#pragma GCC unroll 6
      for (int j = 0; j < NC; ++j) {
        const __m256 x = _mm256_broadcast_ss(bj[j] + k);
        lo[j] = _mm256_fmadd_ps(al, x, lo[j]);
        hi[j] = _mm256_fmadd_ps(ah, x, hi[j]);
      }
    }
  }
#pragma GCC unroll 6
  for (int j = 0; j < NC; ++j) {
    _mm256_storeu_ps(c + j * ldc, lo[j]);
    _mm256_storeu_ps(c + j * ldc + 8, hi[j]);
  }
}

// run_gathered's AVX2 path: per tile of six columns and 16 rows, the six columns' runs
// staying in L1 across the panels of m.
__attribute__((target("avx2,fma"))) void run_avx2_gathered(Index m, Index k, const float* packed,
                                                           Index n, const float* const* seg,
                                                           int nseg, float* c, Index ldc) noexcept {
  const Index mp = (m + kMr - 1) / kMr * kMr, ks = k / nseg;
  alignas(32) float edge[kMr * kNr];
  for (Index j0 = 0; j0 < n; j0 += kNr) {
    const Index nb = std::min(kNr, n - j0);
    const float* const* run = seg + j0 * nseg;
    for (Index p = 0; p < mp; p += kMr) {
      float* ct = c + j0 * ldc + p;
      const Index rows = std::min(kMr, m - p);
      float* dst = rows == kMr ? ct : edge;
      const Index ld = rows == kMr ? ldc : kMr;
      const float* a = packed + p * k;
      switch (nb) {
        case 6:
          micro_16xn_runs<6>(nseg, ks, a, run, dst, ld);
          break;
        case 5:
          micro_16xn_runs<5>(nseg, ks, a, run, dst, ld);
          break;
        case 4:
          micro_16xn_runs<4>(nseg, ks, a, run, dst, ld);
          break;
        case 3:
          micro_16xn_runs<3>(nseg, ks, a, run, dst, ld);
          break;
        case 2:
          micro_16xn_runs<2>(nseg, ks, a, run, dst, ld);
          break;
        default:
          micro_16xn_runs<1>(nseg, ks, a, run, dst, ld);
      }
      if (rows != kMr)
        for (Index j = 0; j < nb; ++j)
          for (Index i = 0; i < rows; ++i) ct[j * ldc + i] = edge[j * kMr + i];
    }
  }
}
#endif

}  // namespace

bool PackedGemm::cpu_has_avx2_fma() noexcept {
#ifdef ECHOSIGHT_PACKED_GEMM_X86
  return __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma");
#else
  return false;
#endif
}

PackedGemm::PackedGemm(const float* a, Index lda, Index m, Index k, Index max_n, Isa isa,
                       Index max_gathered_n)
    : m_(m), k_(k), avx2_(isa == Isa::kBest && cpu_has_avx2_fma()) {
  if (avx2_) {
    // Panels of 16 rows (the last zero-padded), each k-major: panel p, depth d at
    // p k + d 16, aligned for the micro-kernel's loads.
    const Index mp = (m + kMr - 1) / kMr * kMr;
    packed_.assign(std::size_t(mp * k + kAlignFloats), 0.0f);
    float* base = packed_.data();
    while (reinterpret_cast<std::uintptr_t>(base) % (kAlignFloats * sizeof(float)) != 0) ++base;
    for (Index p = 0; p < mp; p += kMr)
      for (Index d = 0; d < k; ++d)
        for (Index i = 0; i < kMr && p + i < m; ++i) base[p * k + d * kMr + i] = a[d * lda + p + i];
    offset_ = base - packed_.data();
  } else {
    packed_.resize(std::size_t(m * k));
    for (Index d = 0; d < k; ++d)
      std::memcpy(packed_.data() + d * m, a + d * lda, sizeof(float) * std::size_t(m));
    eigen_ = std::make_unique<PreallocatedGemm<Eigen::ColMajor>>(m, max_n, k);
    gathered_.resize(std::size_t(std::min(max_n, max_gathered_n) * k));
  }
}

void PackedGemm::run_gathered(Index n, const float* const* seg, int nseg, float* c,
                              Index ldc) noexcept {
  if (n <= 0 || nseg <= 0) return;
#ifdef ECHOSIGHT_PACKED_GEMM_X86
  if (avx2_) {
    run_avx2_gathered(m_, k_, packed_.data() + offset_, n, seg, nseg, c, ldc);
    return;
  }
#endif
  const Index ks = k_ / nseg;
  for (Index j = 0; j < n; ++j)
    for (int t = 0; t < nseg; ++t)
      std::copy_n(seg[j * nseg + t], ks, gathered_.data() + j * k_ + t * ks);
  run(n, gathered_.data(), k_, c, ldc, false);
}

PackedGemm::~PackedGemm() = default;

void PackedGemm::run(Index n, const float* b, Index ldb, float* c, Index ldc, bool accumulate,
                     const float* bias, bool relu) noexcept {
  if (n <= 0) return;
#ifdef ECHOSIGHT_PACKED_GEMM_X86
  if (avx2_) {
    run_avx2(m_, k_, packed_.data() + offset_, n, b, ldb, c, ldc, accumulate, bias, relu);
    return;
  }
#endif
  if (!accumulate) {  // Eigen's GEMM only accumulates
    if (ldc == m_)
      std::fill_n(c, m_ * n, 0.0f);
    else
      for (Index j = 0; j < n; ++j) std::fill_n(c + j * ldc, m_, 0.0f);
  }
  eigen_->run(m_, n, k_, packed_.data(), m_, b, ldb, c, ldc);
  if (!bias && !relu) return;
  for (Index j = 0; j < n; ++j) {
    Eigen::Map<Eigen::VectorXf> col(c + j * ldc, m_);
    if (bias) col += Eigen::Map<const Eigen::VectorXf>(bias, m_);
    if (relu) col = col.cwiseMax(0.0f);
  }
}

}  // namespace echosight
