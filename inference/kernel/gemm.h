#pragma once
// res += lhs * rhs (float, column-major result) through Eigen's blocked GEMM with its packing
// buffers allocated once, for kernels whose run() must not allocate: the public
// `noalias() = A * B` builds a blocking per product and takes the packing buffers from the heap
// whenever they exceed EIGEN_STACK_ALLOCATION_LIMIT.
// Contract: construct with the largest product it will run (allocates); run() any product no
// larger in any dimension, noexcept, no heap allocation, single-threaded. Operands are raw
// pointers with strides, so strided slots of a larger buffer (a channel range of concatenated
// activations) are used in place.
#include <Eigen/Core>

namespace echosight {

// LhsOrder: Eigen::ColMajor (column k of lhs at lhs + k * lhs_stride) or Eigen::RowMajor (row i
// at lhs + i * lhs_stride). rhs is column-major (column j at rhs + j * rhs_stride), res too
// (column j at res + j * res_stride).
template <int LhsOrder = Eigen::ColMajor>
class PreallocatedGemm {
 public:
  PreallocatedGemm(Eigen::Index max_rows, Eigen::Index max_cols, Eigen::Index max_depth)
      : blocking_(max_rows, max_cols, max_depth, 1, true) {
    blocking_.allocateAll();
  }

  void run(Eigen::Index rows, Eigen::Index cols, Eigen::Index depth, const float* lhs,
           Eigen::Index lhs_stride, const float* rhs, Eigen::Index rhs_stride, float* res,
           Eigen::Index res_stride) noexcept {
    Kernel::run(rows, cols, depth, lhs, lhs_stride, rhs, rhs_stride, res, 1, res_stride, 1.0f,
                blocking_, nullptr);
  }

 private:
  using Kernel =
      Eigen::internal::general_matrix_matrix_product<Eigen::Index, float, LhsOrder, false, float,
                                                     Eigen::ColMajor, false, Eigen::ColMajor, 1>;
  using Blocking =
      Eigen::internal::gemm_blocking_space<Eigen::ColMajor, float, float, Eigen::Dynamic,
                                           Eigen::Dynamic, Eigen::Dynamic, 1, false>;
  Blocking blocking_;
};

}  // namespace echosight
