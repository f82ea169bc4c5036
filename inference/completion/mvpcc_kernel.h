#pragma once
// The multi-view completion generator (completion/mvpcc_spec.h) on Eigen, for the budgeted
// worker: views x S x S x 3 XYZ views in (multi_view.h's [view][row][col][channel] layout),
// inpainted views out in the same layout. The same arithmetic as the libtorch generator
// (training/mvpcc_torch.h) on the same weight file: conv 4x4 stride 2 pad 1 through im2col +
// GEMM, transposed conv 4x4 stride 2 pad 1 and the 3x3 output conv through GEMM + col2im
// (kernel/packed_gemm.h: AVX2/FMA where the CPU has it, else Eigen's GEMM; the per-pixel
// loops likewise, completion/mvpcc_pixel_ops.h), instance norm
// (affine, eps 1e-5, per view and channel over the view's pixels), leaky ReLU 0.2 / ReLU /
// sigmoid, the fusion conv 1x1 over the concatenated bottlenecks, U-Net skips by channel
// concatenation. Parity with libtorch at most 1e-3 (tests/completion/torch/).
// Contract: load() on any thread allocates everything (weights, every activation, the im2col
// and GEMM buffers) from the spec; run() on one thread at a time, noexcept, no heap allocation,
// no locks, single-threaded (the worker owns its core).
#include <Eigen/Core>
#include <memory>
#include <string>

#include "inference/completion/mvpcc_spec.h"
#include "inference/kernel/packed_gemm.h"
#include "inference/weights_file.h"

namespace echosight::completion {

class MvpccKernel {
 public:
  // The kernel for a generator weight file (its architecture string gives the spec; every
  // tensor of the libtorch generator must be present with its shape), or nullptr and *error
  // naming the tensor or key that is wrong. isa: kPortable forces the baseline x86-64 paths
  // (Eigen's GEMM, 4-wide loops) on any CPU, for the tests that compare the two.
  static std::unique_ptr<MvpccKernel> load(const seg::WeightFile& weights, std::string* error,
                                           PackedGemm::Isa isa = PackedGemm::Isa::kBest);
  ~MvpccKernel();

  // in, out: spec().views * size * size * 3 floats each, [view][row][col][channel], values in
  // [0, 1]; out may not alias in.
  void run(const float* in, float* out) noexcept;

  const MvpccSpec& spec() const noexcept;
  bool uses_avx2() const noexcept;               // the AVX2 + FMA paths run
  std::size_t values_per_call() const noexcept;  // views * size * size * 3

 private:
  struct Impl;
  explicit MvpccKernel(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace echosight::completion
