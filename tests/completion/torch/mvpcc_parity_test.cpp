// The Eigen completion kernel against the libtorch generator on the same weights: a small
// network and the shipped cpu preset, on sparse random views and on a projected partial
// surface, every output value within 1e-3. The instance norms' affine parameters are moved
// away from their initial 1 / 0 before the export, so a kernel that skipped them would fail.
#include <gtest/gtest.h>

#include <cstdio>
#include <random>

#include "inference/completion/mvpcc_kernel.h"
#include "inference/completion/projection.h"
#include "inference/training/mvpcc_torch.h"

namespace echosight::completion {

// A seeded generator with every instance norm's weight in [0.5, 1.5] and bias in [-0.3, 0.3].
MvpccGenerator mvpcc_parity_generator(const MvpccSpec& spec, std::uint64_t seed) {
  torch::manual_seed(seed);
  MvpccGenerator g(spec);
  torch::NoGradGuard ng;
  for (auto& p : g->named_parameters()) {
    if (p.key().find("_norm.weight") != std::string::npos)
      p.value().uniform_(0.5, 1.5);
    else if (p.key().find("_norm.bias") != std::string::npos)
      p.value().uniform_(-0.3, 0.3);
  }
  g->eval();
  return g;
}

// Views x S x S x 3 ([view][row][col][channel]): a fraction `fill` of the pixels foreground
// with channels uniform in [0, 1], the rest 0 (background).
std::vector<float> mvpcc_parity_sparse_views(const MvpccSpec& spec, double fill,
                                             std::uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> u(0.0f, 1.0f);
  std::vector<float> v(std::size_t(spec.views) * spec.size * spec.size * 3, 0.0f);
  for (std::size_t p = 0; p < v.size(); p += 3)
    if (u(rng) < fill)
      for (int c = 0; c < 3; ++c) v[p + std::size_t(c)] = u(rng);
  return v;
}

// The input the worker will feed: a sparse partial surface (half a sphere, points on one side
// of a cutting plane) projected into the rig's four views.
std::vector<float> mvpcc_parity_projected_views(const MvpccSpec& spec, std::uint32_t seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<float> n(0.0f, 1.0f);
  std::vector<Eigen::Vector3f> pts;
  while (pts.size() < 1500) {
    Eigen::Vector3f p(n(rng), n(rng), n(rng));
    p = 0.6f * p.normalized();
    if (p.x() + 0.3f * p.z() > -0.1f) pts.push_back(p);
  }
  const MultiView mv = project_points(ViewRig(spec.size, spec.size), pts);
  EXPECT_GT(mv.foreground_count(), 500u);
  return mv.data;
}

// max |kernel - libtorch| over every output value of one call on `in`.
float mvpcc_parity_max_diff(MvpccGenerator& g, MvpccKernel& kernel, const std::vector<float>& in) {
  const MvpccSpec& s = g->spec();
  EXPECT_EQ(in.size(), kernel.values_per_call());
  std::vector<float> ours(kernel.values_per_call(), -1.0f);
  kernel.run(in.data(), ours.data());
  torch::NoGradGuard ng;
  // [view][row][col][channel] -> torch's (batch, view, channel, row, col).
  const torch::Tensor x = torch::from_blob(const_cast<float*>(in.data()),
                                           {1, s.views, s.size, s.size, 3}, torch::kFloat)
                              .permute({0, 1, 4, 2, 3})
                              .contiguous();
  const torch::Tensor y = g->forward(x).permute({0, 1, 3, 4, 2}).contiguous();
  const torch::Tensor k =
      torch::from_blob(ours.data(), {1, s.views, s.size, s.size, 3}, torch::kFloat);
  return (y - k).abs().max().item<float>();
}

std::unique_ptr<MvpccKernel> mvpcc_parity_kernel(MvpccGenerator& g) {
  std::string error;
  auto k = MvpccKernel::load(g->export_weights(), &error);
  EXPECT_TRUE(k) << error;
  return k;
}

TEST(MvpccKernelParity, SmallNetworkMatchesLibtorchOnSparseAndDenseViews) {
  const MvpccSpec spec{32, 8, 3, 4};
  MvpccGenerator g = mvpcc_parity_generator(spec, 11);
  auto kernel = mvpcc_parity_kernel(g);
  ASSERT_TRUE(kernel);
  EXPECT_EQ(kernel->spec().architecture(), spec.architecture());
  for (double fill : {0.1, 1.0}) {
    const float d = mvpcc_parity_max_diff(g, *kernel, mvpcc_parity_sparse_views(spec, fill, 5));
    std::printf("mvpcc parity %s fill %.1f: max |kernel - libtorch| = %.3g\n",
                spec.architecture().c_str(), fill, d);
    EXPECT_LE(d, 1e-3f) << "fill " << fill;
  }
}

TEST(MvpccKernelParity, CpuPresetMatchesLibtorchOnProjectedPointsAndSparseViews) {
  const MvpccSpec spec = MvpccSpec::cpu();
  MvpccGenerator g = mvpcc_parity_generator(spec, 12);
  auto kernel = mvpcc_parity_kernel(g);
  ASSERT_TRUE(kernel);
  const float projected = mvpcc_parity_max_diff(g, *kernel, mvpcc_parity_projected_views(spec, 3));
  const float sparse = mvpcc_parity_max_diff(g, *kernel, mvpcc_parity_sparse_views(spec, 0.05, 4));
  std::printf("mvpcc parity %s: max |kernel - libtorch| = %.3g (projected), %.3g (sparse)\n",
              spec.architecture().c_str(), projected, sparse);
  EXPECT_LE(projected, 1e-3f);
  EXPECT_LE(sparse, 1e-3f);
}

TEST(MvpccKernelParity, OddWidthsAndTwoViewsMatchLibtorch) {
  // Widths 3 and 6 (not multiples of the 4-float blocks, GEMM rows not multiples of 16) and a
  // fusion of two views.
  const MvpccSpec spec{16, 3, 2, 2};
  MvpccGenerator g = mvpcc_parity_generator(spec, 15);
  auto kernel = mvpcc_parity_kernel(g);
  ASSERT_TRUE(kernel);
  const float d = mvpcc_parity_max_diff(g, *kernel, mvpcc_parity_sparse_views(spec, 0.5, 9));
  std::printf("mvpcc parity %s: max |kernel - libtorch| = %.3g\n", spec.architecture().c_str(), d);
  EXPECT_LE(d, 1e-3f);
}

TEST(MvpccKernelParity, RepeatedRunsGiveIdenticalOutput) {
  // Every buffer is overwritten or re-initialised per call: nothing leaks between calls.
  const MvpccSpec spec{32, 8, 3, 4};
  MvpccGenerator g = mvpcc_parity_generator(spec, 13);
  auto kernel = mvpcc_parity_kernel(g);
  ASSERT_TRUE(kernel);
  const std::vector<float> a = mvpcc_parity_sparse_views(spec, 0.2, 6),
                           b = mvpcc_parity_sparse_views(spec, 0.9, 7);
  std::vector<float> first(kernel->values_per_call()), again(first.size()), other(first.size());
  kernel->run(a.data(), first.data());
  kernel->run(b.data(), other.data());
  kernel->run(a.data(), again.data());
  EXPECT_EQ(first, again);
  EXPECT_NE(first, other);
}

TEST(MvpccKernelParity, TheComparisonSeesAChangedNormWeight) {
  // The parity measure is sensitive: one decoder norm's scale changed in the file alone
  // moves the kernel's output well past the 1e-3 tolerance.
  const MvpccSpec spec{32, 8, 3, 4};
  MvpccGenerator g = mvpcc_parity_generator(spec, 14);
  seg::WeightFile w = g->export_weights();
  bool changed = false;
  for (seg::WeightTensor& t : w.tensors)
    if (t.name == "dec1_norm.weight") {
      for (float& v : t.data) v *= 1.5f;
      changed = true;
    }
  ASSERT_TRUE(changed);
  std::string error;
  auto kernel = MvpccKernel::load(w, &error);
  ASSERT_TRUE(kernel) << error;
  EXPECT_GT(mvpcc_parity_max_diff(g, *kernel, mvpcc_parity_sparse_views(spec, 0.3, 8)), 1e-2f);
}

}  // namespace echosight::completion
