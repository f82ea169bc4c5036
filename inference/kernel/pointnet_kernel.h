#pragma once
// The fixed-size PointNet segmentation kernel: 1024 normalised points in, per-point class
// logits out, on Eigen with weights folded at load time:
//  - batch norm folded into each layer's weight and bias (W' = diag(s) W, b' = s (b - mean) + beta,
//    s = gamma / sqrt(var + eps));
//  - the input T-Net's 3x3 matrix applied to the points (p' = T^T p, as libtorch's x T) before
//    the first mlp1 layer, whose weights stay packed;
//  - the first head layer split into its local and global columns: the global part (W_g g + b)
//    is computed once per cloud, not once per point;
//  - points processed in chunks of kChunk so each chunk's activations stay in cache, with the
//    max-pools reduced as chunks go; the two pooled layers' products are reduced tile by tile
//    as the GEMM makes them (PackedGemm::run_max_pool), never stored.
//  - every layer's folded weights packed once for PackedGemm (kernel/packed_gemm.h): its AVX2 +
//    FMA micro-kernel where the CPU has them (checked at run time), Eigen's GEMM otherwise;
//  - zero-skipping in every layer that reads a ReLU'd activation (only the depths where one of
//    a tile's six points is non-zero are multiplied), with the points run in Morton order of
//    their coordinates so a tile's six are neighbours and share their zeros; the logits come
//    back in the caller's order and are bit for bit the dense kernel's. Its time therefore
//    depends on the activations (docs/benchmarks.md: 1.4-1.5x less on the shipped model).
// load() refuses weights that are not finite after folding (the error names the layer).
// Contract: construct/load on any thread (allocates everything: folded and packed weights,
// activation buffers, the GEMM packing buffers); run() on one thread at a time, noexcept, no
// heap allocation, no locks. Single-threaded (EIGEN_DONT_PARALLELIZE): the worker owns its core.
#include <Eigen/Core>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "inference/kernel/packed_gemm.h"
#include "inference/pointnet_spec.h"
#include "inference/weights_file.h"

namespace echosight::seg {

class PointNetKernel {
 public:
  static constexpr int kPoints = 1024;
  static constexpr int kChunk = 128;

  // The kernel for a weight file (its architecture string gives the spec; every tensor must be
  // present with the spec's shape), or nullptr and *error. isa: kPortable forces Eigen's GEMM
  // (tests compare both paths).
  static std::unique_ptr<PointNetKernel> load(const WeightFile& weights, std::string* error,
                                              PackedGemm::Isa isa = PackedGemm::Isa::kBest);
  ~PointNetKernel();

  // xyz: kPoints x 3 (interleaved, normalised as dataset/scene.h normalise_cloud);
  // logits: kPoints x classes, point-major. With rotations() R > 1: the mean of the logits of
  // R passes, the cloud turned about z by 2 pi r / R in pass r (R times the work).
  void run(const float* xyz, float* logits) noexcept;
  // Test-time rotations (1: one pass, the default). Why: the network is trained on clouds
  // turned at random about z, so its answers at different turns are different draws of the
  // same function and their mean has less variance. Allocates its buffers: call at start-up.
  void set_rotations(int rotations);
  int rotations() const noexcept { return rotations_; }
  // Zero-skipping in the GEMMs of the layers that read a ReLU'd activation (on after load();
  // PackedGemm::set_skip_zeros: the logits are the same, bit for bit, either way; off is the
  // bench's dense anchor and a test's reference). Allocates: call at start-up.
  void set_skip_zeros(bool on);
  bool skips_zeros() const noexcept { return skip_zeros_; }
  // Per-point argmax of logits.
  void labels(const float* logits, std::uint8_t* out) const noexcept;

  const PointNetSpec& spec() const noexcept { return spec_; }
  // The layers run on the AVX2 + FMA micro-kernel.
  bool uses_avx2() const noexcept { return head0_local_gemm_ && head0_local_gemm_->uses_avx2(); }

 private:
  struct Layer {
    Eigen::VectorXf b;  // batch norm folded
    bool relu = true;
    std::unique_ptr<PackedGemm> gemm;  // the folded out x in weights, packed (null for head.0)
  };
  explicit PointNetKernel(const PointNetSpec& spec);
  void run_once(const float* xyz, float* logits) noexcept;  // Morton order, then run_sorted
  void run_sorted(const float* xyz, float* logits) noexcept;
  // out (g.rows() x cols, contiguous) = relu?(W in + bias) with in (g.depth() x cols,
  // contiguous), W the weights g was packed from.
  static void dense(PackedGemm& g, const float* bias, bool relu, const float* in, float* out,
                    int cols) noexcept;

  PointNetSpec spec_;
  std::vector<Layer> tnet_conv_, tnet_fc_, mlp1_, mlp2_, head_;
  Layer tnet_out_;
  // head.0's columns for the local and for the global part, packed.
  std::unique_ptr<PackedGemm> head0_local_gemm_, head0_global_gemm_;
  Eigen::VectorXf head0_bias_;
  // Per-call state, sized once.
  Eigen::MatrixXf xyz_t_;  // the points times the T-Net's matrix, 3 x kPoints
  Eigen::MatrixXf local_;  // local features, local_width x kPoints
  Eigen::VectorXf pool_, fc_a_, fc_b_, head0_global_part_;
  std::vector<float> buf_a_, buf_b_;
  std::vector<std::uint64_t> order_;  // per point: Morton code << 16 | index, sorted
  std::vector<float> sorted_xyz_, sorted_logits_;
  int rotations_ = 1;
  bool skip_zeros_ = false;
  std::vector<float> turned_xyz_, turned_logits_;  // sized by set_rotations
};

}  // namespace echosight::seg
