#pragma once
// C = A B or C += A B with a constant A (a layer's weights) packed once, for the convolution
// kernels' hot path. The project is built for baseline x86-64 (SSE2), so Eigen's GEMM runs
// 4-wide without FMA; on a CPU with AVX2 and FMA (checked at run time) this uses its own
// 16 x 6 AVX2/FMA micro-kernel instead (about twice Eigen's SSE2 throughput here), else
// Eigen's GEMM with preallocated packing buffers (kernel/gemm.h). Both paths give the same
// products up to float rounding order (tests/completion/packed_gemm_test.cpp).
// Layouts: A m x k column-major; B k x n column-major with column j at b + j * ldb (im2col
// columns, or each pixel's channels); C m x n column-major, column j at c + j * ldc (a channel
// slot of a wider buffer is fine).
// Contract: the constructor allocates (the packed A, Eigen's packing buffers for products of up
// to max_n columns); run() is noexcept, allocates nothing, takes no locks, single-threaded;
// one PackedGemm is used by one thread at a time.
#include <Eigen/Core>
#include <cstdint>
#include <memory>
#include <vector>

#include "inference/kernel/gemm.h"

namespace echosight {

class PackedGemm {
 public:
  enum class Isa { kBest, kPortable };  // kBest: AVX2 + FMA when the CPU has them
  // max_gathered_n: the most columns run_gathered() will take (0: it is not used); max_pool:
  // run_max_pool() will be used (the portable path then keeps an m x max_n product buffer).
  PackedGemm(const float* a, Eigen::Index lda, Eigen::Index m, Eigen::Index k, Eigen::Index max_n,
             Isa isa = Isa::kBest, Eigen::Index max_gathered_n = 0, bool max_pool = false);
  ~PackedGemm();

  // C (m x n) = A B, or C += A B when accumulate; n <= max_n. With an epilogue, each column
  // then gets + bias (m values, when bias is not null) and max(0, .) (when relu), as the tile is
  // stored: a layer's bias and activation without two more passes over its output.
  void run(Eigen::Index n, const float* b, Eigen::Index ldb, float* c, Eigen::Index ldc,
           bool accumulate, const float* bias = nullptr, bool relu = false) noexcept;

  // C (m x n) = A B for a B gathered from runs: column j is the concatenation of nseg runs of
  // k / nseg floats, run t at seg[j nseg + t] (an implicit-GEMM convolution: each run one
  // input pixel's channels, a zero pixel where the tap leaves the image); n <= max_n and
  // <= max_gathered_n, nseg divides k. The portable path copies the columns into a buffer
  // sized at construction.
  void run_gathered(Eigen::Index n, const float* const* seg, int nseg, float* c,
                    Eigen::Index ldc) noexcept;

  // pool[i] = max(pool[i], max over j < n of (A B)(i, j) + bias[i]) for i < m, n <= max_n, the
  // product never stored: a layer followed by a max-pool over its columns. A pool that starts at
  // 0 gives the max-pool of the ReLU'd layer (max(0, max z) = max relu(z)), exactly.
  // Needs max_pool at construction.
  void run_max_pool(Eigen::Index n, const float* b, Eigen::Index ldb, const float* bias,
                    float* pool) noexcept;

  // B is a ReLU'd activation (about half its entries 0): the AVX2 path then multiplies, per
  // tile of six columns, only the depths where one of them is not 0. Exact: what it skips is
  // 0 x a (finite A); for k <= 256 bit for bit the dense result (up to a zero's sign). Affects
  // run() and run_max_pool(); the portable path ignores it. Allocates: call at start-up.
  void set_skip_zeros(bool on);
  bool skips_zeros() const noexcept { return skip_zeros_; }

  bool uses_avx2() const noexcept { return avx2_; }
  Eigen::Index rows() const noexcept { return m_; }
  Eigen::Index depth() const noexcept { return k_; }
  // The CPU runs the AVX2 + FMA path.
  static bool cpu_has_avx2_fma() noexcept;

 private:
  Eigen::Index m_, k_;
  bool avx2_;
  std::vector<float> packed_;  // AVX2: 16-row panels, k-major; portable: A column-major
  Eigen::Index offset_ = 0;    // AVX2: the panels' 32-byte aligned start in packed_
  std::unique_ptr<PreallocatedGemm<Eigen::ColMajor>> eigen_;
  std::vector<float> gathered_;  // portable run_gathered's B: max_gathered_n x k
  std::vector<float> pooled_;    // portable run_max_pool's product: m x max_n
  bool skip_zeros_ = false;
  std::vector<std::int32_t> depths_;  // zero-skipping: a tile's non-zero depths (k + 8)
};

}  // namespace echosight
