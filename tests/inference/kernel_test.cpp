// The folded kernel against a plain, unfolded per-point evaluation of the same network (runs
// without libtorch; the libtorch parity test is tests/torch/parity_test.cpp).
#include <gtest/gtest.h>

#include <algorithm>
#include <numeric>
#include <random>

#include "inference/dataset/procedural_shapes.h"
#include "inference/dataset/scene.h"
#include "inference/kernel/pointnet_kernel.h"
#include "inference/seg_classes.h"
#include "inference/weights_file.h"

using namespace echosight::seg;

namespace {
WeightFile random_weights(const PointNetSpec& spec, std::uint32_t seed) {
  std::mt19937 g(seed);
  WeightFile w;
  w.architecture = spec.architecture();
  for (const DenseLayer& d : spec.layers()) {
    std::normal_distribution<float> nd(0, 1.0f / std::sqrt(float(d.in)));
    std::uniform_real_distribution<float> u(0.5f, 1.5f), c(-0.2f, 0.2f);
    WeightTensor wt{d.name + ".weight", {d.out, d.in}, {}};
    for (int i = 0; i < d.out * d.in; ++i)
      wt.data.push_back(d.name == "tnet.out" ? 0.1f * nd(g) : nd(g));
    w.tensors.push_back(wt);
    WeightTensor b{d.name + ".bias", {d.out}, {}};
    for (int i = 0; i < d.out; ++i) b.data.push_back(c(g));
    w.tensors.push_back(b);
    if (!d.batch_norm_relu) continue;
    for (const char* s : {".bn.weight", ".bn.bias", ".bn.running_mean", ".bn.running_var"}) {
      WeightTensor t{d.name + s, {d.out}, {}};
      for (int i = 0; i < d.out; ++i)
        t.data.push_back(std::string(s).find("bias") != std::string::npos ||
                                 std::string(s).find("mean") != std::string::npos
                             ? c(g)
                             : u(g));
      w.tensors.push_back(t);
    }
  }
  return w;
}

// Plain evaluation in double, straight from the unfolded tensors.
std::vector<double> reference(const WeightFile& w, const PointNetSpec& spec, const float* xyz) {
  const int N = PointNetKernel::kPoints;
  using Mat = std::vector<std::vector<double>>;  // [channel][point]
  const auto layer = [&](const DenseLayer& d, const Mat& in) {
    const auto* W = w.find(d.name + ".weight");
    const auto* B = w.find(d.name + ".bias");
    Mat out(std::size_t(d.out), std::vector<double>(in[0].size()));
    for (int o = 0; o < d.out; ++o)
      for (std::size_t p = 0; p < in[0].size(); ++p) {
        double s = B->data[std::size_t(o)];
        for (int i = 0; i < d.in; ++i)
          s += double(W->data[std::size_t(o * d.in + i)]) * in[std::size_t(i)][p];
        if (d.batch_norm_relu) {
          const auto at = [&](const char* n) {
            return double(w.find(d.name + n)->data[std::size_t(o)]);
          };
          s = (s - at(".bn.running_mean")) / std::sqrt(at(".bn.running_var") + kBatchNormEps) *
                  at(".bn.weight") +
              at(".bn.bias");
          s = std::max(s, 0.0);
        }
        out[std::size_t(o)][p] = s;
      }
    return out;
  };
  const auto pool = [](const Mat& m) {
    Mat g(m.size(), std::vector<double>(1));
    for (std::size_t c = 0; c < m.size(); ++c)
      g[c][0] = *std::max_element(m[c].begin(), m[c].end());
    return g;
  };
  const auto layers = spec.layers();
  Mat x(3, std::vector<double>(std::size_t(N)));
  for (int p = 0; p < N; ++p)
    for (int a = 0; a < 3; ++a) x[std::size_t(a)][std::size_t(p)] = xyz[3 * p + a];
  std::size_t i = 0;
  Mat h = x;
  for (; layers[i].name.rfind("tnet.conv", 0) == 0; ++i) h = layer(layers[i], h);
  h = pool(h);
  for (; layers[i].name != "tnet.out"; ++i) h = layer(layers[i], h);
  h = layer(layers[i++], h);
  double T[3][3];
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) T[r][c] = h[std::size_t(3 * r + c)][0] + (r == c);
  Mat xt(3, std::vector<double>(std::size_t(N)));
  for (int p = 0; p < N; ++p)
    for (int c = 0; c < 3; ++c)
      for (int r = 0; r < 3; ++r)
        xt[std::size_t(c)][std::size_t(p)] += x[std::size_t(r)][std::size_t(p)] * T[r][c];
  h = xt;
  for (; layers[i].name.rfind("mlp1.", 0) == 0; ++i) h = layer(layers[i], h);
  Mat cat = h;  // the local feature: mlp1's output, then the first spec.skip mlp2 outputs
  for (int m = 0; layers[i].name.rfind("mlp2.", 0) == 0; ++i, ++m) {
    h = layer(layers[i], h);
    if (m < spec.skip) cat.insert(cat.end(), h.begin(), h.end());
  }
  const Mat g = pool(h);
  for (const auto& row : g) cat.push_back(std::vector<double>(std::size_t(N), row[0]));
  h = cat;
  for (; i < layers.size(); ++i) h = layer(layers[i], h);
  std::vector<double> logits(std::size_t(N * spec.classes));
  for (int p = 0; p < N; ++p)
    for (int c = 0; c < spec.classes; ++c)
      logits[std::size_t(p * spec.classes + c)] = h[std::size_t(c)][std::size_t(p)];
  return logits;
}

// The kernel's logits over three random clouds agree with the unfolded double reference.
void expect_matches_reference(PointNetKernel& kernel, const WeightFile& w,
                              const PointNetSpec& spec) {
  std::mt19937 g(5);
  std::normal_distribution<float> nd(0, 0.5f);
  std::vector<float> logits(PointNetKernel::kPoints * std::size_t(spec.classes));
  for (int cloud = 0; cloud < 3; ++cloud) {
    std::vector<float> xyz(3 * PointNetKernel::kPoints);
    for (auto& v : xyz) v = nd(g);
    kernel.run(xyz.data(), logits.data());
    const std::vector<double> ref = reference(w, spec, xyz.data());
    double worst = 0, scale = 0;
    for (std::size_t i = 0; i < ref.size(); ++i) {
      worst = std::max(worst, std::fabs(ref[i] - logits[i]));
      scale = std::max(scale, std::fabs(ref[i]));
    }
    EXPECT_LE(worst, 1e-4 * std::max(1.0, scale)) << "cloud " << cloud;
    EXPECT_GT(scale, 0.1) << "logits should not be trivially zero";
    std::vector<std::uint8_t> lab(PointNetKernel::kPoints);
    kernel.labels(logits.data(), lab.data());
    EXPECT_LT(lab[0], spec.classes);
  }
}
}  // namespace

TEST(PointNetKernel, FoldedKernelMatchesUnfoldedReference) {
  PointNetSpec spec = PointNetSpec::cpu(kSegClassCount);
  spec.tnet_conv = {16, 32, 64};  // small widths keep the double reference quick
  spec.tnet_fc = {32, 16};
  spec.mlp2 = {32, 48, 96};
  spec.head = {64, 32, 16};
  const WeightFile w = random_weights(spec, 4);
  // Both GEMM paths: the AVX2 + FMA micro-kernel (where the CPU has it) and Eigen's.
  for (const echosight::PackedGemm::Isa isa :
       {echosight::PackedGemm::Isa::kBest, echosight::PackedGemm::Isa::kPortable}) {
    SCOPED_TRACE(isa == echosight::PackedGemm::Isa::kBest ? "best GEMM" : "portable GEMM");
    std::string error;
    auto k = PointNetKernel::load(w, &error, isa);
    ASSERT_TRUE(k) << error;
    EXPECT_EQ(k->uses_avx2(), isa == echosight::PackedGemm::Isa::kBest &&
                                  echosight::PackedGemm::cpu_has_avx2_fma());
    expect_matches_reference(*k, w, spec);
  }
}

// With skip, mlp2's first outputs join the local feature (rows written into the local buffer with
// its stride, then read back from it by the next layer).
TEST(PointNetKernel, SkipLayersJoinTheLocalFeature) {
  for (const int skip : {1, 2}) {
    SCOPED_TRACE("skip " + std::to_string(skip));
    PointNetSpec spec = PointNetSpec::cpu(kSegClassCount);
    spec.tnet_conv = {16, 32, 64};
    spec.tnet_fc = {32, 16};
    spec.mlp1 = {24, 20};  // widths not multiples of the micro-kernel's 16 rows
    spec.mlp2 = {28, 40, 96};
    spec.head = {64, 32, 16};
    spec.skip = skip;
    EXPECT_EQ(spec.local_width(), skip == 1 ? 20 + 28 : 20 + 28 + 40);
    const WeightFile w = random_weights(spec, 7);
    for (const echosight::PackedGemm::Isa isa :
         {echosight::PackedGemm::Isa::kBest, echosight::PackedGemm::Isa::kPortable}) {
      std::string error;
      auto k = PointNetKernel::load(w, &error, isa);
      ASSERT_TRUE(k) << error;
      EXPECT_EQ(k->spec().skip, skip);
      expect_matches_reference(*k, w, spec);
    }
  }
}

// Zero-skipping and the Morton order change the work, not the numbers: on the shipped model
// and a procedural scene (the activations the worker meets) and on random weights with a
// Gaussian cloud, the logits with zero-skipping are those without, bit for bit, and a shuffled
// cloud gives the same logits shuffled alike, bit for bit.
TEST(PointNetKernel, ZeroSkippingAndPointOrderLeaveTheLogitsUnchanged) {
  const WeightLoad shipped = read_weight_file(std::string(ECHOSIGHT_SOURCE_DIR) +
                                              "/inference/weights/pointnet_seg_cpu.esw");
  ASSERT_TRUE(shipped.error.empty()) << shipped.error;
  PointNetSpec small = PointNetSpec::cpu(kSegClassCount);
  small.mlp2 = {32, 48, 96};
  small.skip = 1;
  for (const WeightFile& w : {shipped.file, random_weights(small, 11)}) {
    SCOPED_TRACE(w.architecture);
    std::string error;
    auto k = PointNetKernel::load(w, &error);
    ASSERT_TRUE(k) << error;
    EXPECT_TRUE(k->skips_zeros());  // the default
    const std::size_t classes = static_cast<std::size_t>(k->spec().classes);
    const std::size_t n = PointNetKernel::kPoints;
    std::vector<float> xyz(3 * n);
    DatasetRng rng(5);
    SampledCloud cloud;
    ASSERT_TRUE(sample_cloud(make_scene(random_airplane(rng, 0.004f), SceneVariant::kOneSide, rng),
                             n, rng, &cloud));
    std::mt19937 g(2);
    std::normal_distribution<float> nd(0, 0.4f);
    for (int c = 0; c < 2; ++c) {
      if (c == 0)
        xyz = cloud.xyz;
      else
        for (float& v : xyz) v = nd(g);
      std::vector<float> skipped(n * classes), dense(n * classes), shuffled_out(n * classes);
      k->set_skip_zeros(true);
      k->run(xyz.data(), skipped.data());
      k->set_skip_zeros(false);
      k->run(xyz.data(), dense.data());
      k->set_skip_zeros(true);
      EXPECT_EQ(skipped, dense) << (c == 0 ? "scene" : "gaussian");
      std::vector<std::size_t> perm(n);
      std::iota(perm.begin(), perm.end(), std::size_t{0});
      std::shuffle(perm.begin(), perm.end(), g);
      std::vector<float> shuffled(3 * n);
      for (std::size_t p = 0; p < n; ++p)
        std::copy_n(xyz.data() + 3 * perm[p], 3, shuffled.data() + 3 * p);
      k->run(shuffled.data(), shuffled_out.data());
      for (std::size_t p = 0; p < n; ++p)
        for (std::size_t i = 0; i < classes; ++i)
          ASSERT_EQ(shuffled_out[p * classes + i], skipped[perm[p] * classes + i]) << p;
    }
  }
}

// Test-time rotations: the logits are the mean of the kernel's on the cloud turned about z by
// 2 pi r / R; set_rotations(1) is the single pass again.
TEST(PointNetKernel, RotationsAverageTheTurnedClouds) {
  PointNetSpec spec = PointNetSpec::cpu(kSegClassCount);
  spec.tnet_conv = {16, 32, 64};
  spec.tnet_fc = {32, 16};
  spec.mlp2 = {32, 48, 96};
  spec.head = {64, 32, 16};
  const WeightFile w = random_weights(spec, 9);
  std::string error;
  auto averaged = PointNetKernel::load(w, &error);
  auto single = PointNetKernel::load(w, &error);
  ASSERT_TRUE(averaged && single) << error;
  std::mt19937 g(3);
  std::normal_distribution<float> nd(0, 0.4f);
  std::vector<float> xyz(3 * PointNetKernel::kPoints), turned(xyz.size());
  for (auto& v : xyz) v = nd(g);
  const std::size_t n = PointNetKernel::kPoints * std::size_t(spec.classes);
  std::vector<float> got(n), one(n), sum(n, 0.0f);
  const int R = 4;
  for (int r = 0; r < R; ++r) {
    const double a = 2.0 * 3.14159265358979323846 * r / R;
    for (int p = 0; p < PointNetKernel::kPoints; ++p) {
      turned[3 * p] = float(std::cos(a) * xyz[3 * p] - std::sin(a) * xyz[3 * p + 1]);
      turned[3 * p + 1] = float(std::sin(a) * xyz[3 * p] + std::cos(a) * xyz[3 * p + 1]);
      turned[3 * p + 2] = xyz[3 * p + 2];
    }
    single->run(turned.data(), one.data());
    for (std::size_t i = 0; i < n; ++i) sum[i] += one[i] / R;
  }
  averaged->set_rotations(R);
  EXPECT_EQ(averaged->rotations(), R);
  averaged->run(xyz.data(), got.data());
  double worst = 0, spread = 0;
  single->run(xyz.data(), one.data());
  for (std::size_t i = 0; i < n; ++i) {
    worst = std::max(worst, double(std::fabs(got[i] - sum[i])));
    spread = std::max(spread, double(std::fabs(got[i] - one[i])));
  }
  EXPECT_LE(worst, 1e-5);
  EXPECT_GT(spread, 1e-3) << "the turned copies should change the logits";
  averaged->set_rotations(1);
  averaged->run(xyz.data(), got.data());
  EXPECT_EQ(got, one);
}
