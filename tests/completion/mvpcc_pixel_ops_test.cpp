// The completion kernel's per-pixel loops (completion/mvpcc_pixel_ops.h): the AVX2 variant
// against the portable one, and both against double-precision references, on channel counts
// that are and are not multiples of the 8-float packet and on widths that exercise the output
// conv's four-pixel blocks, its tail and its edges.
#include "inference/completion/mvpcc_pixel_ops.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <vector>

#include "inference/kernel/packed_gemm.h"

namespace echosight::completion {

namespace {

std::vector<float> mvpcc_pixel_ops_random(std::size_t n, std::uint32_t seed, float lo = -1.0f,
                                          float hi = 1.0f) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> u(lo, hi);
  std::vector<float> v(n);
  for (float& x : v) x = u(rng);
  return v;
}

std::vector<MvpccPixelOps> mvpcc_pixel_ops_variants() {
  return {MvpccPixelOps::portable(), MvpccPixelOps::best()};
}

}  // namespace

TEST(MvpccPixelOps, BestIsTheAvx2VariantWhereTheCpuHasIt) {
  const bool avx2 = PackedGemm::cpu_has_avx2_fma();
  EXPECT_EQ(MvpccPixelOps::best().sigmoid != MvpccPixelOps::portable().sigmoid, avx2);
}

TEST(MvpccPixelOps, AffineActAndMomentsMatchTheReference) {
  for (const MvpccPixelOps& ops : mvpcc_pixel_ops_variants())
    for (int c : {1, 3, 8, 16, 20, 64}) {
      const std::ptrdiff_t pixels = 37, stride = c + 5;
      std::vector<float> x = mvpcc_pixel_ops_random(std::size_t(pixels * stride), 11u + c);
      const std::vector<float> x0 = x;
      const std::vector<float> scale = mvpcc_pixel_ops_random(std::size_t(c), 3u, 0.5f, 2.0f);
      const std::vector<float> offset = mvpcc_pixel_ops_random(std::size_t(c), 4u);
      std::vector<float> s(std::size_t(c), 0.5f), q(std::size_t(c), 0.25f);
      ops.add_moments(x.data(), pixels, stride, c, s.data(), q.data());
      for (int i = 0; i < c; ++i) {
        double rs = 0.5, rq = 0.25;
        for (std::ptrdiff_t p = 0; p < pixels; ++p) {
          rs += x0[std::size_t(p * stride + i)];
          rq += double(x0[std::size_t(p * stride + i)]) * x0[std::size_t(p * stride + i)];
        }
        EXPECT_NEAR(s[std::size_t(i)], rs, 1e-5) << "c " << c << " channel " << i;
        EXPECT_NEAR(q[std::size_t(i)], rq, 1e-5) << "c " << c << " channel " << i;
      }
      ops.affine_act(x.data(), pixels, stride, scale.data(), offset.data(), 0.2f, c);
      for (std::ptrdiff_t p = 0; p < pixels; ++p)
        for (int i = 0; i < stride; ++i) {
          const std::size_t at = std::size_t(p * stride + i);
          if (i >= c) {  // the slot's other channels are left alone
            ASSERT_EQ(x[at], x0[at]);
            continue;
          }
          const double y = double(x0[at]) * scale[std::size_t(i)] + offset[std::size_t(i)];
          ASSERT_NEAR(x[at], std::max(y, 0.2 * y), 1e-6) << "c " << c;
        }
    }
}

TEST(MvpccPixelOps, SigmoidMatchesTheReferenceOverItsWholeRange) {
  std::vector<float> x0;
  for (int i = -2000; i <= 2000; ++i) x0.push_back(float(i) * 0.05f);  // -100 .. 100
  for (const MvpccPixelOps& ops : mvpcc_pixel_ops_variants()) {
    std::vector<float> x = x0;
    ops.sigmoid(x.data(), std::ptrdiff_t(x.size()));
    for (std::size_t i = 0; i < x.size(); ++i) {
      const double r = 1.0 / (1.0 + std::exp(-double(x0[i])));
      ASSERT_NEAR(x[i], r, 2e-7 + 2e-6 * r) << "x " << x0[i];
    }
  }
}

// Tap products with a known structure: tap (ky 4 + kx) c + co of input pixel (row a, ix) =
// a value drawn per (a, ix, tap, co); the reference sums the taps the transposed conv's
// geometry selects.
TEST(MvpccPixelOps, DeconvRowSumsTheTapsOfEachOutputColumn) {
  for (const MvpccPixelOps& ops : mvpcc_pixel_ops_variants())
    for (int c : {3, 8, 16, 24})
      for (int ny : {1, 2}) {
        const int width = 7;
        const std::ptrdiff_t pix = 16 * c, stride = c + 2;
        std::vector<float> taps[2] = {mvpcc_pixel_ops_random(std::size_t(width * pix), 21u + c),
                                      mvpcc_pixel_ops_random(std::size_t(width * pix), 22u + c)};
        const float* rows[2] = {taps[0].data(), taps[1].data()};
        const int ky[2] = {1, 3};
        std::vector<float> out(std::size_t(2 * width * stride), 9.0f), s(std::size_t(c), 0.0f),
            q(std::size_t(c), 0.0f);
        ops.deconv_row(rows, ky, ny, width, c, out.data(), stride, s.data(), q.data());
        std::vector<double> rs(std::size_t(c), 0.0), rq(std::size_t(c), 0.0);
        for (int ox = 0; ox < 2 * width; ++ox)
          for (int co = 0; co < c; ++co) {
            double r = 0;
            for (int a = 0; a < ny; ++a)
              for (int kx = 0; kx < 4; ++kx) {
                // ox = 2 ix - 1 + kx
                if ((ox + 1 - kx) % 2 != 0) continue;
                const int ix = (ox + 1 - kx) / 2;
                if (ox + 1 - kx < 0 || ix >= width) continue;
                r += taps[a][std::size_t(ix * pix + (ky[a] * 4 + kx) * c + co)];
              }
            ASSERT_NEAR(out[std::size_t(ox * stride + co)], r, 1e-5)
                << "c " << c << " ny " << ny << " ox " << ox << " co " << co;
            rs[std::size_t(co)] += r;
            rq[std::size_t(co)] += r * r;
          }
        for (int co = 0; co < c; ++co) {
          EXPECT_NEAR(s[std::size_t(co)], rs[std::size_t(co)], 1e-4);
          EXPECT_NEAR(q[std::size_t(co)], rq[std::size_t(co)], 1e-4);
        }
        for (int ox = 0; ox < 2 * width; ++ox)  // channels past c untouched
          for (std::ptrdiff_t i = c; i < stride; ++i)
            ASSERT_EQ(out[std::size_t(ox * stride + i)], 9.0f);
      }
}

TEST(MvpccPixelOps, OutputConvRowMatchesTheReferenceIncludingItsEdges) {
  for (const MvpccPixelOps& ops : mvpcc_pixel_ops_variants())
    for (int cin : {3, 8, 16, 24})
      for (int width : {2, 5, 6, 7, 13, 16}) {
        std::vector<float> rows[3] = {
            mvpcc_pixel_ops_random(std::size_t(width * cin), 31u + cin),
            mvpcc_pixel_ops_random(std::size_t(width * cin), 32u + cin),
            std::vector<float>(std::size_t(width * cin), 0.0f)};  // the padding below the image
        const float* in[3] = {rows[0].data(), rows[1].data(), rows[2].data()};
        const std::vector<float> w = mvpcc_pixel_ops_random(std::size_t(27 * cin), 33u + cin);
        const float bias[3] = {0.5f, -0.25f, 1.0f};
        std::vector<float> out(std::size_t(3 * width) + 1, 9.0f);
        ops.conv3x3_rgb_row(in, width, cin, w.data(), bias, out.data());
        for (int ox = 0; ox < width; ++ox)
          for (int co = 0; co < 3; ++co) {
            double r = bias[co];
            for (int ky = 0; ky < 3; ++ky)
              for (int kx = 0; kx < 3; ++kx) {
                const int ix = ox + kx - 1;
                if (ix < 0 || ix >= width) continue;
                for (int ci = 0; ci < cin; ++ci)
                  r += double(w[std::size_t(co * 9 * cin + (ky * 3 + kx) * cin + ci)]) *
                       in[ky][std::size_t(ix * cin + ci)];
              }
            ASSERT_NEAR(out[std::size_t(ox * 3 + co)], r, 1e-4)
                << "cin " << cin << " width " << width << " ox " << ox << " co " << co;
          }
        EXPECT_EQ(out.back(), 9.0f) << "wrote past the row";
      }
}

}  // namespace echosight::completion
