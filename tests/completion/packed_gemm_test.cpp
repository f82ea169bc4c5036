// PackedGemm (inference/kernel/packed_gemm.h), the completion kernel's GEMM: both paths (the
// AVX2 micro-kernel where the CPU has it, Eigen's GEMM) against a double-precision product on
// shapes that hit every edge: rows not a multiple of the 16-row panel, columns not a multiple
// of the 6-column tile, depth beyond one 256-deep block, strided B and C, overwrite and
// accumulate, with and without the bias + ReLU epilogue; the max-pool form against the maximum
// of the reference's columns.
#include "inference/kernel/packed_gemm.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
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

// run_max_pool: pool(i) = max(pool(i), max_j (A B)(i, j) + bias(i)), the product never stored;
// both paths against the maximum over the columns of a double-precision product, from a pool
// of 0 (a ReLU'd layer's max-pool) and from a pool above some rows' maxima (left as it was).
TEST(PackedGemm, MaxPoolMatchesTheMaximumOfADoublePrecisionProduct) {
  for (PackedGemm::Isa isa : {PackedGemm::Isa::kBest, PackedGemm::Isa::kPortable})
    for (Eigen::Index m : {1, 5, 16, 17, 36, 130})
      for (Eigen::Index k : {1, 7, 64, 300})
        for (Eigen::Index n : {1, 5, 6, 13, 128})
          for (bool with_bias : {false, true}) {
            const Eigen::Index ldb = k + 2;
            std::mt19937 rng(std::uint32_t(m * 7 + k * 131 + n * 3 + with_bias));
            std::uniform_real_distribution<float> u(-1.0f, 1.0f);
            std::vector<float> a(std::size_t(m * k)), b(std::size_t(ldb * n)),
                bias(static_cast<std::size_t>(m));
            for (float& x : a) x = u(rng);
            for (float& x : b) x = u(rng);
            for (float& x : bias) x = u(rng);
            std::vector<double> ref(std::size_t(m), -1e300);
            for (Eigen::Index j = 0; j < n; ++j)
              for (Eigen::Index i = 0; i < m; ++i) {
                double r = with_bias ? double(bias[std::size_t(i)]) : 0.0;
                for (Eigen::Index d = 0; d < k; ++d)
                  r += double(a[std::size_t(d * m + i)]) * double(b[std::size_t(j * ldb + d)]);
                ref[std::size_t(i)] = std::max(ref[std::size_t(i)], r);
              }
            // Every third row starts above its maximum and must keep its value.
            std::vector<float> pool(std::size_t(m) + 1, 0.0f);
            for (Eigen::Index i = 0; i < m; i += 3)
              pool[std::size_t(i)] = float(std::max(0.0, ref[std::size_t(i)]) + 1.0);
            const std::vector<float> pool0 = pool;
            pool.back() = 42.0f;  // past m: untouched
            PackedGemm g(a.data(), m, m, k, n, isa, 0, /*max_pool=*/true);
            g.run_max_pool(n, b.data(), ldb, with_bias ? bias.data() : nullptr, pool.data());
            double worst = 0;
            for (Eigen::Index i = 0; i < m; ++i) {
              const double want = std::max(double(pool0[std::size_t(i)]), ref[std::size_t(i)]);
              worst = std::max(worst, std::abs(pool[std::size_t(i)] - want) / (1 + std::abs(want)));
              if (i % 3 == 0) {
                EXPECT_EQ(pool[std::size_t(i)], pool0[std::size_t(i)]) << i;
              }
            }
            EXPECT_EQ(pool.back(), 42.0f);
            EXPECT_LT(worst, 1e-5 * std::sqrt(double(k)) + 1e-6)
                << "m " << m << " k " << k << " n " << n << " bias " << with_bias
                << (g.uses_avx2() ? " avx2" : " portable");
          }
}

// set_skip_zeros: B a ReLU'd activation. On shapes past every edge, with B about half zeros
// (each entry zero with probability 0.5, and some depths zero in every column, as a tile of
// neighbouring points shares them), run() and run_max_pool() with zero-skipping give the
// dense result bit for bit while the depth fits one block (k <= 256), and match a
// double-precision product beyond it; a NaN in B still reaches its columns.
TEST(PackedGemm, ZeroSkippingEqualsTheDenseProduct) {
  if (!PackedGemm::cpu_has_avx2_fma())
    GTEST_SKIP() << "no AVX2 + FMA: the portable path ignores it";
  for (Eigen::Index m : {1, 5, 16, 17, 36, 130})
    for (Eigen::Index k : {1, 7, 9, 64, 255, 300})
      for (Eigen::Index n : {1, 5, 6, 13, 128})
        for (bool accumulate : {false, true}) {
          const Eigen::Index ldb = k + 2, ldc = m + 5;
          std::mt19937 rng(std::uint32_t(m * 31 + k * 7 + n * 3 + accumulate));
          std::uniform_real_distribution<float> u(-1.0f, 1.0f);
          std::bernoulli_distribution half(0.5), rare(0.2);
          std::vector<float> a(std::size_t(m * k)), b(std::size_t(ldb * n)),
              c0(std::size_t(ldc * n)), bias(static_cast<std::size_t>(m));
          for (float& x : a) x = u(rng);
          for (float& x : c0) x = u(rng);
          for (float& x : bias) x = u(rng);
          std::vector<bool> dead(static_cast<std::size_t>(k));
          for (Eigen::Index d = 0; d < k; ++d) dead[std::size_t(d)] = rare(rng);
          for (Eigen::Index j = 0; j < n; ++j)
            for (Eigen::Index d = 0; d < k; ++d)
              b[std::size_t(j * ldb + d)] =
                  dead[std::size_t(d)] || half(rng) ? 0.0f : std::max(0.0f, u(rng));
          PackedGemm dense(a.data(), m, m, k, n, PackedGemm::Isa::kBest, 0, true);
          PackedGemm sparse(a.data(), m, m, k, n, PackedGemm::Isa::kBest, 0, true);
          sparse.set_skip_zeros(true);
          ASSERT_TRUE(sparse.skips_zeros());
          std::vector<float> cd = c0, cs = c0;
          dense.run(n, b.data(), ldb, cd.data(), ldc, accumulate, bias.data(), true);
          sparse.run(n, b.data(), ldb, cs.data(), ldc, accumulate, bias.data(), true);
          std::vector<float> pd(static_cast<std::size_t>(m), 0.0f), ps = pd;
          dense.run_max_pool(n, b.data(), ldb, bias.data(), pd.data());
          sparse.run_max_pool(n, b.data(), ldb, bias.data(), ps.data());
          double worst = 0;
          for (Eigen::Index j = 0; j < n; ++j)
            for (Eigen::Index i = 0; i < ldc; ++i) {
              const std::size_t at = std::size_t(j * ldc + i);
              if (i >= m) {
                ASSERT_EQ(cs[at], c0[at]);  // C's padding rows are left alone
                continue;
              }
              double r = accumulate ? c0[at] : 0.0;
              for (Eigen::Index d = 0; d < k; ++d)
                r += double(a[std::size_t(d * m + i)]) * double(b[std::size_t(j * ldb + d)]);
              r = std::max(0.0, r + double(bias[std::size_t(i)]));
              worst = std::max(worst, std::abs(cs[at] - r) / (1 + std::abs(r)));
              if (k <= 256) {
                ASSERT_EQ(cs[at], cd[at]) << "m " << m << " k " << k << " n " << n;
              }
            }
          EXPECT_LT(worst, 1e-5 * std::sqrt(double(k)) + 1e-6)
              << "m " << m << " k " << k << " n " << n << " accumulate " << accumulate;
          for (Eigen::Index i = 0; i < m; ++i) {
            if (k <= 256) {
              ASSERT_EQ(ps[std::size_t(i)], pd[std::size_t(i)]) << "m " << m << " k " << k;
            } else {
              EXPECT_NEAR(ps[std::size_t(i)], pd[std::size_t(i)], 1e-4);
            }
          }
        }
  // A NaN among the zeros is multiplied, not skipped: its column comes out NaN.
  const Eigen::Index m = 16, k = 40, n = 6;
  std::vector<float> a(std::size_t(m * k), 0.5f), b(std::size_t(k * n), 0.0f),
      c(std::size_t(m * n), 0.0f);
  b[std::size_t(3 * k + 17)] = std::numeric_limits<float>::quiet_NaN();
  PackedGemm g(a.data(), m, m, k, n);
  g.set_skip_zeros(true);
  g.run(n, b.data(), k, c.data(), m, false);
  for (Eigen::Index j = 0; j < n; ++j) EXPECT_EQ(std::isnan(c[std::size_t(j * m)]), j == 3) << j;
}

}  // namespace echosight
