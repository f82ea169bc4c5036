// Bucketed FPS must give exactly the picks of the O(n k) reference for the same start.
#include "inference/fps.h"

#include <gtest/gtest.h>

#include <random>
#include <vector>

using namespace echosight::seg;

namespace {
std::vector<std::uint32_t> plain(const std::vector<float>& xyz, std::size_t k, std::size_t start) {
  std::vector<std::uint32_t> out(k);
  farthest_point_sample_plain(xyz.data(), xyz.size() / 3, k, start, out.data());
  return out;
}
std::vector<std::uint32_t> fast(const std::vector<float>& xyz, std::size_t k, std::size_t start) {
  std::vector<std::uint32_t> out(k);
  FarthestPointSampler s(xyz.size() / 3);
  EXPECT_TRUE(s.sample(xyz.data(), xyz.size() / 3, k, start, out.data()));
  return out;
}
void expect_same(const std::vector<float>& xyz, std::size_t k, std::size_t start) {
  const auto a = plain(xyz, k, start), b = fast(xyz, k, start);
  for (std::size_t j = 0; j < k; ++j) ASSERT_EQ(a[j], b[j]) << "pick " << j;
}
}  // namespace

TEST(Fps, PlainPicksTheFarthestPoint) {
  // 1-D points 0, 1, 10, 4: from 0 the farthest is 10, then 4 (|4-0|=4 < |4-10|=6 -> 4), then 1.
  const std::vector<float> xyz = {0, 0, 0, 1, 0, 0, 10, 0, 0, 4, 0, 0};
  EXPECT_EQ(plain(xyz, 4, 0), (std::vector<std::uint32_t>{0, 2, 3, 1}));
}

TEST(Fps, BucketedMatchesPlainOnRandomClouds) {
  std::mt19937 g(7);
  std::normal_distribution<float> nd(0, 1);
  for (std::size_t n : {1u, 5u, 64u, 65u, 1000u, 5000u}) {
    std::vector<float> xyz(3 * n);
    for (auto& v : xyz) v = nd(g);
    for (std::size_t start : {std::size_t{0}, n / 2, n - 1})
      expect_same(xyz, std::min<std::size_t>(n, 300), start);
  }
}

TEST(Fps, BucketedMatchesPlainOnAdversarialClouds) {
  // Integer grid (massive distance ties), all-equal points, duplicates, a line, two far clusters.
  std::vector<float> grid;
  for (int x = 0; x < 12; ++x)
    for (int y = 0; y < 12; ++y)
      for (int z = 0; z < 12; ++z) grid.insert(grid.end(), {float(x), float(y), float(z)});
  expect_same(grid, 500, 0);
  expect_same(grid, 500, 777);
  expect_same(std::vector<float>(3 * 300, 2.5f), 100, 3);
  std::vector<float> dup;
  for (int i = 0; i < 400; ++i) dup.insert(dup.end(), {float(i % 7), 0.5f * float(i % 3), 0});
  expect_same(dup, 200, 10);
  std::vector<float> line;
  for (int i = 0; i < 2000; ++i) line.insert(line.end(), {1e-3f * float(i), 0, 0});
  expect_same(line, 400, 1000);
  std::vector<float> clusters;
  std::mt19937 g(3);
  std::uniform_real_distribution<float> u(0, 1e-3f);
  for (int i = 0; i < 3000; ++i)
    clusters.insert(clusters.end(), {u(g) + (i % 2 ? 1e3f : 0), u(g), u(g)});
  expect_same(clusters, 1024, 5);
}

TEST(Fps, MoreThanNPicksRepeatLowestIndex) {
  const std::vector<float> xyz = {0, 0, 0, 1, 0, 0, 2, 0, 0};
  EXPECT_EQ(plain(xyz, 5, 1), fast(xyz, 5, 1));
  EXPECT_EQ(plain(xyz, 5, 1)[3], 0u);
}

TEST(Fps, RejectsBadArguments) {
  FarthestPointSampler s(10);
  std::vector<float> xyz(3 * 20, 0);
  std::uint32_t out[4];
  EXPECT_FALSE(s.sample(xyz.data(), 20, 4, 0, out)) << "more points than the capacity";
  EXPECT_FALSE(s.sample(xyz.data(), 0, 4, 0, out));
  EXPECT_FALSE(s.sample(xyz.data(), 5, 4, 5, out)) << "start out of range";
}

TEST(Fps, NearestPickMatchesBruteForceAndPlain) {
  std::mt19937 g(9);
  std::uniform_real_distribution<float> u(0, 1);
  std::vector<float> xyz(3 * 3000);
  for (auto& v : xyz) v = u(g);
  for (int i = 0; i < 300; ++i) xyz[3 * std::size_t(i + 1000)] = xyz[3 * std::size_t(i)];  // ties
  const std::size_t n = 3000, k = 200;
  std::vector<std::uint32_t> out_p(k), out_f(k), near_p(n), near_f(n);
  farthest_point_sample_plain(xyz.data(), n, k, 0, out_p.data(), near_p.data());
  FarthestPointSampler s(n);
  ASSERT_TRUE(s.sample(xyz.data(), n, k, 0, out_f.data(), near_f.data()));
  EXPECT_EQ(near_p, near_f);
  for (std::size_t i = 0; i < n; ++i) {
    float best = 1e30f;
    for (std::size_t j = 0; j < k; ++j) {
      const float* a = &xyz[3 * i];
      const float* b = &xyz[3 * out_p[j]];
      best = std::min(best, (a[0] - b[0]) * (a[0] - b[0]) + (a[1] - b[1]) * (a[1] - b[1]) +
                                (a[2] - b[2]) * (a[2] - b[2]));
    }
    const float* a = &xyz[3 * i];
    const float* b = &xyz[3 * out_p[near_p[i]]];
    EXPECT_EQ((a[0] - b[0]) * (a[0] - b[0]) + (a[1] - b[1]) * (a[1] - b[1]) +
                  (a[2] - b[2]) * (a[2] - b[2]),
              best);
  }
}
