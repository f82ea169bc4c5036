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
#include <memory>
#include <vector>

#include "kernel/gemm.h"

namespace echosight {

class PackedGemm {
 public:
  enum class Isa { kBest, kPortable };  // kBest: AVX2 + FMA when the CPU has them
  // max_gathered_n: the most columns run_gathered() will take (0: it is not used).
  PackedGemm(const float* a, Eigen::Index lda, Eigen::Index m, Eigen::Index k, Eigen::Index max_n,
             Isa isa = Isa::kBest, Eigen::Index max_gathered_n = 0);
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
};

}  // namespace echosight
