#include "pipeline/runtime/latency_histogram.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <random>
#include <vector>

using namespace echosight;

TEST(LatencyHistogram, BucketsAreMonotonicAndContainTheirValues) {
  std::uint64_t prev_edge = 0;
  for (int i = 1; i < LatencyHistogram::kBuckets; ++i) {
    EXPECT_GT(LatencyHistogram::upper_edge(i), prev_edge);
    prev_edge = LatencyHistogram::upper_edge(i);
  }
  for (std::uint64_t v : {0ULL, 1ULL, 15ULL, 16ULL, 17ULL, 1000ULL, 123456789ULL, 1ULL << 40}) {
    const int i = LatencyHistogram::index_of(v);
    EXPECT_LE(v, LatencyHistogram::upper_edge(i));
    if (i > 0) {
      EXPECT_GT(v, LatencyHistogram::upper_edge(i - 1));
    }
  }
}

TEST(LatencyHistogram, PercentilesWithinBucketResolution) {
  LatencyHistogram h;
  std::mt19937 rng(1);
  std::lognormal_distribution<double> d(10.0, 1.0);
  std::vector<std::int64_t> v;
  for (int i = 0; i < 100000; ++i) {
    v.push_back(static_cast<std::int64_t>(d(rng)));
    h.record(v.back());
  }
  std::sort(v.begin(), v.end());
  for (double q : {0.5, 0.9, 0.99}) {
    const double exact = static_cast<double>(v[static_cast<std::size_t>(q * v.size()) - 1]);
    EXPECT_NEAR(static_cast<double>(h.percentile_ns(q)), exact, exact * 0.07) << "q=" << q;
  }
  EXPECT_EQ(h.max_ns(), static_cast<std::uint64_t>(v.back()));
  EXPECT_EQ(h.count(), 100000u);
}

TEST(LatencyHistogram, NegativeAndHugeValuesDoNotCorrupt) {
  LatencyHistogram h;
  h.record(-5);
  h.record(INT64_MAX);
  EXPECT_EQ(h.count(), 2u);
  EXPECT_EQ(h.percentile_ns(0.0), 0u);
}
