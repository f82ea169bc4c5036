#include "inference/kernel/packed_gemm.h"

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
// kIndexed: only the depths idx[0..kc) (ascending) are multiplied, A's at a + idx[t] 16 and B's
// at b[j] + idx[t]: the zero-skipping path, where the other depths hold 0 in all NC columns.
// kPool: the max-pool epilogue instead of the store: c (16 values) = max(c, max over the NC
// columns of the tile + bias); the whole depth in this call, 16 valid rows.
template <int NC, bool kIndexed = false, bool kPool = false>
__attribute__((target("avx2,fma"))) inline void micro_16xn(
    Index kc, const float* a, const float* const* b, float* c, Index ldc, bool accumulate,
    const float* bias, bool relu, const std::int32_t* idx = nullptr) noexcept {
  __m256 lo[NC], hi[NC];
  const float* bj[NC];
#pragma GCC unroll 6
  for (int j = 0; j < NC; ++j) {
    lo[j] = _mm256_setzero_ps();
    hi[j] = _mm256_setzero_ps();
    bj[j] = b[j];
  }
  for (Index t = 0; t < kc; ++t) {
    const Index k = kIndexed ? Index{idx[t]} : t;
    const float* ak = a + k * kMr;
    const __m256 al = _mm256_load_ps(ak), ah = _mm256_load_ps(ak + 8);
#pragma GCC unroll 6
    for (int j = 0; j < NC; ++j) {
      const __m256 x = _mm256_broadcast_ss(bj[j] + k);
      lo[j] = _mm256_fmadd_ps(al, x, lo[j]);
      hi[j] = _mm256_fmadd_ps(ah, x, hi[j]);
    }
  }
  const __m256 bias_lo = bias ? _mm256_loadu_ps(bias) : _mm256_setzero_ps();
  const __m256 bias_hi = bias ? _mm256_loadu_ps(bias + 8) : _mm256_setzero_ps();
  if constexpr (kPool) {
    __m256 max_lo = lo[0], max_hi = hi[0];
#pragma GCC unroll 6
    for (int j = 1; j < NC; ++j) {
      max_lo = _mm256_max_ps(max_lo, lo[j]);
      max_hi = _mm256_max_ps(max_hi, hi[j]);
    }
    // + bias after the maximum: rounding is monotonic, so max(z_j) + b = max(z_j + b) exactly.
    _mm256_storeu_ps(c, _mm256_max_ps(_mm256_add_ps(max_lo, bias_lo), _mm256_loadu_ps(c)));
    _mm256_storeu_ps(c + 8, _mm256_max_ps(_mm256_add_ps(max_hi, bias_hi), _mm256_loadu_ps(c + 8)));
    return;
  }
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

template <bool kIndexed = false, bool kPool = false>
__attribute__((target("avx2,fma"))) inline void micro(Index nc, Index kc, const float* a,
                                                      const float* const* b, float* c, Index ldc,
                                                      bool accumulate, const float* bias, bool relu,
                                                      const std::int32_t* idx = nullptr) noexcept {
  switch (nc) {
    case 6:
      return micro_16xn<6, kIndexed, kPool>(kc, a, b, c, ldc, accumulate, bias, relu, idx);
    case 5:
      return micro_16xn<5, kIndexed, kPool>(kc, a, b, c, ldc, accumulate, bias, relu, idx);
    case 4:
      return micro_16xn<4, kIndexed, kPool>(kc, a, b, c, ldc, accumulate, bias, relu, idx);
    case 3:
      return micro_16xn<3, kIndexed, kPool>(kc, a, b, c, ldc, accumulate, bias, relu, idx);
    case 2:
      return micro_16xn<2, kIndexed, kPool>(kc, a, b, c, ldc, accumulate, bias, relu, idx);
    default:
      return micro_16xn<1, kIndexed, kPool>(kc, a, b, c, ldc, accumulate, bias, relu, idx);
  }
}

// Row b of the table: the positions of b's set bits, ascending (then zeros): eight depths'
// mask turned into their indices with one store.
struct SetBitTable {
  alignas(32) std::int32_t pos[256][8];
  constexpr SetBitTable() : pos{} {
    for (int b = 0; b < 256; ++b) {
      int n = 0;
      for (int i = 0; i < 8; ++i)
        if (b & (1 << i)) pos[b][n++] = i;
    }
  }
};
constexpr SetBitTable kSetBits;

// The depths d < k at which one of the NC columns cols[j][d] is not 0, ascending, into idx;
// returns their count. idx needs room for k + 8 (each group of eight depths stores eight
// indices, of which its set bits' count stay). A NaN compares unequal to 0, so it is kept and
// propagates as in the dense product.
template <int NC>
__attribute__((target("avx2,fma"))) inline Index nonzero_depths_n(Index k, const float* const* cols,
                                                                  std::int32_t* idx) noexcept {
  Index count = 0, d = 0;
  const __m256 zero = _mm256_setzero_ps();
  for (; d + 8 <= k; d += 8) {
    __m256 any = _mm256_cmp_ps(_mm256_loadu_ps(cols[0] + d), zero, _CMP_NEQ_UQ);
#pragma GCC unroll 6
    for (int j = 1; j < NC; ++j)
      any = _mm256_or_ps(any, _mm256_cmp_ps(_mm256_loadu_ps(cols[j] + d), zero, _CMP_NEQ_UQ));
    const unsigned bits = unsigned(_mm256_movemask_ps(any));
    const __m256i at =
        _mm256_add_epi32(_mm256_load_si256(reinterpret_cast<const __m256i*>(kSetBits.pos[bits])),
                         _mm256_set1_epi32(std::int32_t(d)));
    _mm256_storeu_si256(reinterpret_cast<__m256i*>(idx + count), at);
    count += __builtin_popcount(bits);
  }
  for (; d < k; ++d) {
    bool any = false;
    for (int j = 0; j < NC; ++j) any |= !(cols[j][d] == 0.0f);
    if (any) idx[count++] = std::int32_t(d);
  }
  return count;
}

__attribute__((target("avx2,fma"))) inline Index nonzero_depths(Index k, const float* const* cols,
                                                                Index nb,
                                                                std::int32_t* idx) noexcept {
  switch (nb) {
    case 6:
      return nonzero_depths_n<6>(k, cols, idx);
    case 5:
      return nonzero_depths_n<5>(k, cols, idx);
    case 4:
      return nonzero_depths_n<4>(k, cols, idx);
    case 3:
      return nonzero_depths_n<3>(k, cols, idx);
    case 2:
      return nonzero_depths_n<2>(k, cols, idx);
    default:
      return nonzero_depths_n<1>(k, cols, idx);
  }
}

// run()'s zero-skipping path (B a ReLU'd activation, about half zeros): per tile of six
// columns, the depths where one of them is not 0, then every panel of A over those depths
// only, the whole depth in one pass (the six columns' depths stay in L1; A, up to a few
// hundred KiB for these layers, in L2). The skipped terms are 0 x a, so for k <= kKc (one
// depth block in run_avx2) the result is the dense one bit for bit (up to the sign of a zero).
__attribute__((target("avx2,fma"))) void run_avx2_skip_zeros(Index m, Index k, const float* packed,
                                                             Index n, const float* b, Index ldb,
                                                             float* c, Index ldc, bool accumulate,
                                                             const float* bias, bool relu,
                                                             std::int32_t* idx) noexcept {
  const Index mp = (m + kMr - 1) / kMr * kMr;
  alignas(32) float edge[kMr * kNr];
  alignas(32) float edge_bias[kMr];
  for (Index j0 = 0; j0 < n; j0 += kNr) {
    const Index nb = std::min(kNr, n - j0);
    const float* cols[kNr];
    for (Index j = 0; j < nb; ++j) cols[j] = b + (j0 + j) * ldb;
    const Index kc = nonzero_depths(k, cols, nb, idx);
    for (Index p = 0; p < mp; p += kMr) {
      const float* a = packed + p * k;
      float* ct = c + j0 * ldc + p;
      const Index rows = std::min(kMr, m - p);
      const float* ep_bias = bias ? bias + p : nullptr;
      if (rows == kMr) {
        micro<true>(nb, kc, a, cols, ct, ldc, accumulate, ep_bias, relu, idx);
        continue;
      }
      micro<true>(nb, kc, a, cols, edge, kMr, false, nullptr, false, idx);
      for (Index i = 0; i < kMr; ++i) edge_bias[i] = ep_bias && i < rows ? ep_bias[i] : 0.0f;
      for (Index j = 0; j < nb; ++j)
        for (Index i = 0; i < rows; ++i) {
          const float v = (accumulate ? ct[j * ldc + i] : 0.0f) + edge[j * kMr + i] + edge_bias[i];
          ct[j * ldc + i] = relu ? std::max(v, 0.0f) : v;
        }
    }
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

// run_max_pool's AVX2 path. Per 16-row panel and tile of six columns: the tile's product over
// the whole depth (in depth blocks, as run_avx2) into a 16 x 6 buffer on the stack, then + bias
// and the maximum over its columns into pool. The buffer's store and reload are about 5 % of a
// tile's FMAs at depth 64; what this saves is the m x n product's store and a second pass.
// idx (room for k) not null: zero-skipping as run_avx2_skip_zeros, the tile's depths found
// once for all its panels.
__attribute__((target("avx2,fma"))) void run_avx2_max_pool(Index m, Index k, const float* packed,
                                                           Index n, const float* b, Index ldb,
                                                           const float* bias, float* pool,
                                                           std::int32_t* idx) noexcept {
  const Index mp = (m + kMr - 1) / kMr * kMr;
  alignas(32) float tile[kMr * kNr];
  alignas(32) float row_bias[kMr];
  alignas(32) float row_max[kMr];
  const Index mc = idx ? mp : kMc;  // zero-skipping: all panels per tile, its depths found once
  for (Index m0 = 0; m0 < mp; m0 += mc) {
    const Index m1 = std::min(mp, m0 + mc);
    for (Index j0 = 0; j0 < n; j0 += kNr) {
      const Index nb = std::min(kNr, n - j0);
      const float* whole[kNr];
      for (Index j = 0; j < nb; ++j) whole[j] = b + (j0 + j) * ldb;
      const Index kc = idx ? nonzero_depths(k, whole, nb, idx) : 0;
      for (Index p = m0; p < m1; p += kMr) {
        const Index rows = std::min(kMr, m - p);
        // Full panels over the whole depth in one call: the maximum in the micro-kernel's
        // registers, no tile buffer.
        if (rows == kMr && idx) {
          micro<true, true>(nb, kc, packed + p * k, whole, pool + p, 0, false,
                            bias ? bias + p : nullptr, false, idx);
          continue;
        }
        if (rows == kMr && k <= kKc) {
          micro<false, true>(nb, k, packed + p * k, whole, pool + p, 0, false,
                             bias ? bias + p : nullptr, false);
          continue;
        }
        if (idx) {
          micro<true>(nb, kc, packed + p * k, whole, tile, kMr, false, nullptr, false, idx);
        } else {
          for (Index k0 = 0; k0 < k; k0 += kKc) {
            const float* cols[kNr];
            for (Index j = 0; j < nb; ++j) cols[j] = whole[j] + k0;
            micro(nb, std::min(kKc, k - k0), packed + p * k + k0 * kMr, cols, tile, kMr, k0 > 0,
                  nullptr, false);
          }
        }
        for (Index i = 0; i < kMr; ++i) row_bias[i] = bias && i < rows ? bias[p + i] : 0.0f;
        const __m256 bl = _mm256_load_ps(row_bias), bh = _mm256_load_ps(row_bias + 8);
        __m256 lo = _mm256_add_ps(_mm256_load_ps(tile), bl);
        __m256 hi = _mm256_add_ps(_mm256_load_ps(tile + 8), bh);
        for (Index j = 1; j < nb; ++j) {
          lo = _mm256_max_ps(lo, _mm256_add_ps(_mm256_load_ps(tile + j * kMr), bl));
          hi = _mm256_max_ps(hi, _mm256_add_ps(_mm256_load_ps(tile + j * kMr + 8), bh));
        }
        if (rows == kMr) {
          _mm256_storeu_ps(pool + p, _mm256_max_ps(lo, _mm256_loadu_ps(pool + p)));
          _mm256_storeu_ps(pool + p + 8, _mm256_max_ps(hi, _mm256_loadu_ps(pool + p + 8)));
          continue;
        }
        _mm256_store_ps(row_max, lo);
        _mm256_store_ps(row_max + 8, hi);
        for (Index i = 0; i < rows; ++i) pool[p + i] = std::max(pool[p + i], row_max[i]);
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
                       Index max_gathered_n, bool max_pool)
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
    if (max_pool) pooled_.resize(std::size_t(m * max_n));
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

void PackedGemm::set_skip_zeros(bool on) {
  skip_zeros_ = on;
  depths_.assign(on ? std::size_t(k_) + 8 : 0, 0);  // nonzero_depths writes 8 at a time
}

void PackedGemm::run_max_pool(Index n, const float* b, Index ldb, const float* bias,
                              float* pool) noexcept {
  if (n <= 0) return;
#ifdef ECHOSIGHT_PACKED_GEMM_X86
  if (avx2_) {
    run_avx2_max_pool(m_, k_, packed_.data() + offset_, n, b, ldb, bias, pool,
                      skip_zeros_ ? depths_.data() : nullptr);
    return;
  }
#endif
  run(n, b, ldb, pooled_.data(), m_, false, bias);
  Eigen::Map<Eigen::VectorXf> p(pool, m_);
  p = p.cwiseMax(Eigen::Map<const Eigen::MatrixXf>(pooled_.data(), m_, n).rowwise().maxCoeff());
}

void PackedGemm::run(Index n, const float* b, Index ldb, float* c, Index ldc, bool accumulate,
                     const float* bias, bool relu) noexcept {
  if (n <= 0) return;
#ifdef ECHOSIGHT_PACKED_GEMM_X86
  if (avx2_ && skip_zeros_) {
    run_avx2_skip_zeros(m_, k_, packed_.data() + offset_, n, b, ldb, c, ldc, accumulate, bias, relu,
                        depths_.data());
    return;
  }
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
