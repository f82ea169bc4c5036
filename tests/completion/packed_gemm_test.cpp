// PackedGemm (inference/kernel/packed_gemm.h), the completion kernel's GEMM: both paths (the
// AVX2 micro-kernel where the CPU has it, Eigen's GEMM) against a double-precision product on
// shapes that hit every edge: rows not a multiple of the 16-row panel, columns not a multiple
// of the 6-column tile, depth beyond one 256-deep block, strided B and C, overwrite and
// accumulate, with and without the bias + ReLU epilogue.
#include "kernel/packed_gemm.h"

#include <gtest/gtest.h>

#include <random>

namespace echosight {

// max |C - reference| / (1 + |reference|) over the m x n result, C starting from c0.
// epilogue: + a random bias per row, then max(0, .).
double packed_gemm_test_error(Eigen::Index m, Eigen::Index k, Eigen::Index n, bool accumulate,
                              PackedGemm::Isa isa, bool* used_avx2, bool epilogue = false) {
  std::mt19937 rng(std::uint32_t(m * 7919 + k * 31 + n));
  std::uniform_real_distribution<float> u(-1.0f, 1.0f);
  const Eigen::Index lda = m + 3, ldb = k + 2, ldc = m + 5;
  std::vector<float> a(std::size_t(lda * k)), b(std::size_t(ldb * n)), c(std::size_t(ldc * n));
  for (float& x : a) x = u(rng);
  for (float& x : b) x = u(rng);
  for (float& x : c) x = u(rng);
  std::vector<float> bias(static_cast<std::size_t>(m));
  for (float& x : bias) x = u(rng);
  const std::vector<float> c0 = c;
  PackedGemm g(a.data(), lda, m, k, n, isa);
  *used_avx2 = g.uses_avx2();
  if (epilogue)
    g.run(n, b.data(), ldb, c.data(), ldc, accumulate, bias.data(), /*relu=*/true);
  else
    g.run(n, b.data(), ldb, c.data(), ldc, accumulate);
  double worst = 0;
  for (Eigen::Index j = 0; j < n; ++j) {
    for (Eigen::Index i = 0; i < m; ++i) {
      double r = accumulate ? c0[std::size_t(j * ldc + i)] : 0.0;
      for (Eigen::Index d = 0; d < k; ++d)
        r += double(a[std::size_t(d * lda + i)]) * double(b[std::size_t(j * ldb + d)]);
      if (epilogue) r = std::max(0.0, r + double(bias[std::size_t(i)]));
      worst = std::max(worst, std::abs(c[std::size_t(j * ldc + i)] - r) / (1 + std::abs(r)));
    }
    // C's padding rows (between m and ldc) are left alone.
    for (Eigen::Index i = m; i < ldc; ++i)
      EXPECT_EQ(c[std::size_t(j * ldc + i)], c0[std::size_t(j * ldc + i)]);
  }
  return worst;
}

TEST(PackedGemm, BothPathsMatchADoublePrecisionProductOnEdgeShapes) {
  for (PackedGemm::Isa isa : {PackedGemm::Isa::kBest, PackedGemm::Isa::kPortable})
    for (Eigen::Index m : {1, 5, 16, 17, 36, 130})
      for (Eigen::Index k : {1, 7, 48, 300})
        for (Eigen::Index n : {1, 5, 6, 13, 64})
          for (bool accumulate : {false, true})
            for (bool epilogue : {false, true}) {
              bool avx2 = false;
              const double e = packed_gemm_test_error(m, k, n, accumulate, isa, &avx2, epilogue);
              EXPECT_LT(e, 1e-5 * std::sqrt(double(k)) + 1e-6)
                  << "m " << m << " k " << k << " n " << n << " accumulate " << accumulate
                  << " epilogue " << epilogue << (avx2 ? " avx2" : " portable");
              EXPECT_EQ(avx2, isa == PackedGemm::Isa::kBest && PackedGemm::cpu_has_avx2_fma());
            }
}

// run_gathered: column j of B is nseg runs of k / nseg floats scattered over a buffer (some
// runs shared between columns, as neighbouring output pixels share input pixels), C strided;
// both paths against a double-precision product.
TEST(PackedGemm, GatheredColumnsMatchADoublePrecisionProduct) {
  for (PackedGemm::Isa isa : {PackedGemm::Isa::kBest, PackedGemm::Isa::kPortable})
    for (Eigen::Index m : {3, 16, 17, 32, 40})
      for (int nseg : {1, 2, 4})
        for (Eigen::Index ks : {1, 8, 32, 100})
          for (Eigen::Index n : {1, 5, 6, 13, 64}) {
            const Eigen::Index k = nseg * ks, ldc = 2 * m + 3;
            std::mt19937 rng(std::uint32_t(m * 131 + nseg * 17 + ks * 7 + n));
            std::uniform_real_distribution<float> u(-1.0f, 1.0f);
            std::vector<float> a(std::size_t(m * k)), pool(std::size_t(ks * (n + 3))),
                c(std::size_t(ldc * n), 7.0f);
            for (float& x : a) x = u(rng);
            for (float& x : pool) x = u(rng);
            std::vector<const float*> runs(std::size_t(n * nseg));
            std::uniform_int_distribution<Eigen::Index> pick(0, n + 2);
            for (const float*& r : runs) r = pool.data() + pick(rng) * ks;
            PackedGemm g(a.data(), m, m, k, n, isa, n);
            g.run_gathered(n, runs.data(), nseg, c.data(), ldc);
            double worst = 0;
            for (Eigen::Index j = 0; j < n; ++j) {
              for (Eigen::Index i = 0; i < m; ++i) {
                double r = 0;
                for (int t = 0; t < nseg; ++t)
                  for (Eigen::Index d = 0; d < ks; ++d)
                    r += double(a[std::size_t((t * ks + d) * m + i)]) *
                         double(runs[std::size_t(j * nseg + t)][d]);
                worst =
                    std::max(worst, std::abs(c[std::size_t(j * ldc + i)] - r) / (1 + std::abs(r)));
              }
              for (Eigen::Index i = m; i < ldc; ++i) ASSERT_EQ(c[std::size_t(j * ldc + i)], 7.0f);
            }
            EXPECT_LT(worst, 1e-5 * std::sqrt(double(k)) + 1e-6)
                << "m " << m << " nseg " << nseg << " ks " << ks << " n " << n
                << (g.uses_avx2() ? " avx2" : " portable");
          }
}

}  // namespace echosight
