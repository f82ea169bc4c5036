// The completion kernel without libtorch: what load() refuses (and that the error names the
// key or tensor), the output layout on a network whose output can be worked out by hand, and
// the sizes it reports. Parity with libtorch: tests/completion/torch/mvpcc_parity_test.cpp.
#include "inference/completion/mvpcc_kernel.h"

#include <gtest/gtest.h>

#include <cmath>

#include "inference/completion/object_completer.h"
#include "tests/completion/mvpcc_test_weights.h"

namespace echosight::completion {

// The tensor `name` of w (which must have it).
seg::WeightTensor& mvpcc_kernel_test_tensor(seg::WeightFile& w, const std::string& name) {
  for (seg::WeightTensor& t : w.tensors)
    if (t.name == name) return t;
  ADD_FAILURE() << "no tensor " << name;
  return w.tensors.front();
}

std::string mvpcc_kernel_test_load_error(const seg::WeightFile& w) {
  std::string error;
  EXPECT_FALSE(MvpccKernel::load(w, &error));
  return error;
}

TEST(MvpccKernel, LoadsTheGeneratorsTensorsAndReportsItsSizes) {
  const MvpccSpec spec{32, 8, 3, 4};
  std::string error;
  auto k = MvpccKernel::load(test_support::mvpcc_test_weights(spec), &error);
  ASSERT_TRUE(k) << error;
  EXPECT_EQ(k->spec().architecture(), spec.architecture());
  EXPECT_EQ(k->values_per_call(), std::size_t(4 * 32 * 32 * 3));
  std::vector<float> in(k->values_per_call(), 0.25f), out(in.size(), -1.0f);
  k->run(in.data(), out.data());
  for (float v : out) {
    ASSERT_TRUE(std::isfinite(v));
    ASSERT_GE(v, 0.0f);
    ASSERT_LE(v, 1.0f);
  }
}

TEST(MvpccKernel, RefusesAnotherArchitectureNamingTheKey) {
  seg::WeightFile w = test_support::mvpcc_test_weights({32, 8, 3, 4});
  w.architecture = "pointnet_seg_v1 classes=4";
  EXPECT_NE(mvpcc_kernel_test_load_error(w).find("mvpcc_v1"), std::string::npos);
  w.architecture = "mvpcc_v1 size=32 base=8 depth=3";
  EXPECT_NE(mvpcc_kernel_test_load_error(w).find("'views'"), std::string::npos);
  w.architecture = "mvpcc_v1 size=32 base=8 depth=3 views=4 colour=1";
  EXPECT_NE(mvpcc_kernel_test_load_error(w).find("'colour'"), std::string::npos);
  w.architecture = "mvpcc_v1 size=3x base=8 depth=3 views=4";
  EXPECT_NE(mvpcc_kernel_test_load_error(w).find("'size'"), std::string::npos);
  w.architecture = "mvpcc_v1 size=36 base=8 depth=3 views=4";  // not a multiple of 2^depth
  EXPECT_NE(mvpcc_kernel_test_load_error(w).find("size 36"), std::string::npos);
}

TEST(MvpccKernel, RefusesAMissingTensorNamingIt) {
  seg::WeightFile w = test_support::mvpcc_test_weights({32, 8, 3, 4});
  for (const std::string name : {"enc0_norm.weight", "dec1_norm.bias", "fuse.weight", "out.bias"}) {
    seg::WeightFile v = w;
    std::erase_if(v.tensors, [&](const seg::WeightTensor& t) { return t.name == name; });
    ASSERT_EQ(v.tensors.size() + 1, w.tensors.size()) << name;
    EXPECT_NE(mvpcc_kernel_test_load_error(v).find("'" + name + "'"), std::string::npos) << name;
  }
}

TEST(MvpccKernel, RefusesAWrongShapedTensorNamingIt) {
  seg::WeightFile w = test_support::mvpcc_test_weights({32, 8, 3, 4});
  // dec0 is a transposed conv: [in, out, 4, 4]; the conv layout [out, in, 4, 4] is wrong.
  seg::WeightTensor& d = mvpcc_kernel_test_tensor(w, "dec0.weight");
  std::swap(d.shape[0], d.shape[1]);
  const std::string error = mvpcc_kernel_test_load_error(w);
  EXPECT_NE(error.find("'dec0.weight'"), std::string::npos) << error;
  EXPECT_NE(error.find("shape"), std::string::npos) << error;
}

// The AVX2 paths (PackedGemm's micro-kernels, the implicit-GEMM transposed convs, the 8-wide
// pixel loops, the four-pixel output conv) against the baseline x86-64 ones on the same
// weights: the shipped cpu size, a base width the output conv has no fixed-size kernel for,
// and odd widths that take every fallback.
TEST(MvpccKernel, BestAndPortablePathsAgree) {
  for (const MvpccSpec& spec : {MvpccSpec::cpu(), MvpccSpec{32, 8, 3, 4}, MvpccSpec{16, 3, 2, 2}}) {
    const seg::WeightFile w = test_support::mvpcc_test_weights(spec, 5);
    std::string error;
    auto best = MvpccKernel::load(w, &error);
    ASSERT_TRUE(best) << error;
    auto portable = MvpccKernel::load(w, &error, PackedGemm::Isa::kPortable);
    ASSERT_TRUE(portable) << error;
    EXPECT_EQ(best->uses_avx2(), PackedGemm::cpu_has_avx2_fma());
    EXPECT_FALSE(portable->uses_avx2());
    std::vector<float> in(best->values_per_call()), a(in.size()), b(in.size());
    for (std::size_t i = 0; i < in.size(); ++i) in[i] = float((i * 7919) % 1000) * 1e-3f;
    best->run(in.data(), a.data());
    portable->run(in.data(), b.data());
    double worst = 0;
    for (std::size_t i = 0; i < a.size(); ++i)
      worst = std::max(worst, double(std::abs(a[i] - b[i])));
    EXPECT_LT(worst, 1e-5) << spec.architecture();
  }
}

TEST(MvpccKernel, OutputIsTheOutputConvOfTheLastNormsShiftWithZeroPaddingAtTheBorder) {
  // Every conv weight zero: every instance norm sees a constant (zero-variance) input and
  // outputs its shift, so the last decoder block gives ReLU(beta) at every pixel, and the
  // output is sigmoid(bias_c + sum_ci ReLU(beta_ci) * (sum of w[c][ci] over the taps that
  // fall inside the image)): all 9 taps inside, 6 on an edge, 4 in a corner. Checks the
  // [view][row][col][channel] layout and the output conv's padding.
  const MvpccSpec spec{16, 4, 2, 2};
  seg::WeightFile w = test_support::mvpcc_test_weights(spec);
  for (seg::WeightTensor& t : w.tensors)
    if (t.name.find("_norm") == std::string::npos) std::fill(t.data.begin(), t.data.end(), 0.0f);
  const std::string last = "dec" + std::to_string(spec.depth - 1) + "_norm.bias";
  std::vector<float>& beta = mvpcc_kernel_test_tensor(w, last).data;
  ASSERT_EQ(beta.size(), std::size_t(spec.base));
  beta = {0.5f, -1.0f, 0.25f, 2.0f};  // channel 1 is cut by the ReLU
  std::vector<float>& ow = mvpcc_kernel_test_tensor(w, "out.weight").data;  // [3][4][3][3]
  for (int c = 0; c < 3; ++c)
    for (int ci = 0; ci < spec.base; ++ci)
      for (int t = 0; t < 9; ++t)
        ow[std::size_t((c * spec.base + ci) * 9 + t)] =
            0.1f * float(c + 1) - 0.05f * float(ci) + 0.01f * float(t);
  mvpcc_kernel_test_tensor(w, "out.bias").data = {-1.0f, 0.0f, 0.5f};
  std::string error;
  auto k = MvpccKernel::load(w, &error);
  ASSERT_TRUE(k) << error;
  std::vector<float> in(k->values_per_call()), out(in.size());
  for (std::size_t i = 0; i < in.size(); ++i) in[i] = float(i % 7) / 7.0f;
  k->run(in.data(), out.data());
  const std::vector<float>& bias = mvpcc_kernel_test_tensor(w, "out.bias").data;
  const int S = spec.size;
  for (int v = 0; v < spec.views; ++v)
    for (int y = 0; y < S; ++y)
      for (int x = 0; x < S; ++x)
        for (int c = 0; c < 3; ++c) {
          double z = bias[std::size_t(c)];
          for (int ci = 0; ci < spec.base; ++ci)
            for (int ky = 0; ky < 3; ++ky)
              for (int kx = 0; kx < 3; ++kx) {
                const int iy = y + ky - 1, ix = x + kx - 1;
                if (iy < 0 || iy >= S || ix < 0 || ix >= S) continue;
                z += double(std::max(0.0f, beta[std::size_t(ci)])) *
                     ow[std::size_t((c * spec.base + ci) * 9 + ky * 3 + kx)];
              }
          const float expect = float(1.0 / (1.0 + std::exp(-z)));
          ASSERT_NEAR(out[((std::size_t(v) * S + y) * S + x) * 3 + std::size_t(c)], expect, 1e-5f)
              << "view " << v << " row " << y << " col " << x << " channel " << c;
        }
}

}  // namespace echosight::completion

namespace echosight::completion {

// keep_input: the measured points come out of the completer as they went in (metres), after
// the network's; without it, only the network's.
TEST(ObjectCompleter, KeepInputAddsTheMeasuredPointsToTheNetworksOwn) {
  const MvpccSpec spec{32, 8, 3, 4};
  std::vector<float> xyz;
  for (int i = 0; i < 40; ++i)
    for (float v : {0.01f * static_cast<float>(i % 8), 0.02f * static_cast<float>(i / 8), 1.0f})
      xyz.push_back(v);
  const std::size_t n = xyz.size() / 3;
  auto make = [&](bool keep) {
    std::string error;
    auto k = MvpccKernel::load(test_support::mvpcc_test_weights(spec), &error);
    EXPECT_TRUE(k) << error;
    BackProjectOptions b;
    b.sor_k = 0;  // no point dropped, so the counts add up
    b.keep_input = keep;
    SymmetryOptions off;  // its own test below
    off.enabled = false;
    return ObjectCompleter(std::move(k), 2500, b, off);
  };
  ObjectCompleter without = make(false), with = make(true);
  CompletionStats s0, s1;
  const std::size_t m0 = without.complete(xyz.data(), n, &s0);
  const std::size_t m1 = with.complete(xyz.data(), n, &s1);
  EXPECT_EQ(m1, m0 + n);
  for (std::size_t i = 0; i < n; ++i)
    for (int a = 0; a < 3; ++a)
      EXPECT_NEAR(with.points()[m0 + i][a], xyz[3 * i + static_cast<std::size_t>(a)], 1e-5f);
}

// symmetry: the measured points first, as they went in (metres), then their confirmed
// reflections, then network points; the counts add up.
TEST(ObjectCompleter, SymmetryPutsTheMeasuredPointsFirstAndCountsTheRest) {
  const MvpccSpec spec{32, 8, 3, 4};
  std::vector<float> xyz;
  for (int i = 0; i < 60; ++i)
    for (float v : {0.01f * static_cast<float>(i % 10), 0.02f * static_cast<float>(i / 10),
                    1.0f + 0.002f * static_cast<float>(i % 3)})
      xyz.push_back(v);
  const std::size_t n = xyz.size() / 3;
  std::string error;
  auto k = MvpccKernel::load(test_support::mvpcc_test_weights(spec), &error);
  ASSERT_TRUE(k) << error;
  ObjectCompleter c(std::move(k), 2500);
  CompletionStats s;
  const std::size_t m = c.complete(xyz.data(), n, &s);
  EXPECT_EQ(s.symmetry.reflections, n);
  EXPECT_EQ(s.symmetry.kept + s.symmetry.off_hull + s.symmetry.in_free_space, n);
  EXPECT_EQ(m, n + s.symmetry.kept + s.symmetry.network_added);
  EXPECT_EQ(s.output, m);
  for (std::size_t i = 0; i < n; ++i)
    for (int a = 0; a < 3; ++a)
      EXPECT_NEAR(c.points()[i][a], xyz[3 * i + static_cast<std::size_t>(a)], 1e-5f);
}

}  // namespace echosight::completion
