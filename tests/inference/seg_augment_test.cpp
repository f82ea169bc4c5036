// The training-time augmentation for sweep gaps and floating echoes (inference/dataset/
// seg_augment.h): what a sample keeps, what the slab leaves out, what the echoes replace.
#include "inference/dataset/seg_augment.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cstring>
#include <set>
#include <vector>

#include "inference/seg_classes.h"

using namespace echosight;
using namespace echosight::seg;

namespace {

// n points along x from -0.5 to 0.5 (y = 0, z = 0.1 i / n), every one labelled body, so that a
// point's index can be read back from its x.
DatasetSample line_cloud(std::size_t n, float length = 1.0f) {
  DatasetSample s;
  for (std::size_t i = 0; i < n; ++i) {
    const float x = length * (static_cast<float>(i) / static_cast<float>(n - 1) - 0.5f);
    s.xyz.insert(s.xyz.end(), {x, 0.0f, 0.1f * static_cast<float>(i) / static_cast<float>(n)});
    s.labels.push_back(static_cast<std::uint8_t>(SegClass::kBody));
  }
  return s;
}

// The cloud index of each sample point (-1: not a point of the cloud).
std::vector<int> source_indices(const DatasetSample& s, const std::vector<float>& xyz) {
  std::vector<int> idx;
  for (std::size_t p = 0; p < xyz.size() / 3; ++p) {
    int found = -1;
    for (std::size_t i = 0; i < s.labels.size(); ++i)
      if (std::memcmp(&s.xyz[3 * i], &xyz[3 * p], 3 * sizeof(float)) == 0)
        found = static_cast<int>(i);
    idx.push_back(found);
  }
  return idx;
}

}  // namespace

TEST(SegAugment, WithoutAGapTheSampleIsDistinctPointsOfTheCloudWithTheirLabels) {
  const DatasetSample s = line_cloud(200);
  DatasetRng rng(3);
  std::vector<float> xyz(64 * 3);
  std::vector<std::uint8_t> labels(64);
  const SegAugmentCounts c = augment_seg_sample(s, 64, {}, rng, xyz.data(), labels.data());
  EXPECT_EQ(c.gap_dropped, 0u);
  EXPECT_EQ(c.outliers, 0u);
  const std::vector<int> idx = source_indices(s, xyz);
  EXPECT_EQ(std::count(idx.begin(), idx.end(), -1), 0);
  EXPECT_EQ(std::set<int>(idx.begin(), idx.end()).size(), 64u);
  for (std::uint8_t l : labels) EXPECT_EQ(l, static_cast<std::uint8_t>(SegClass::kBody));
}

TEST(SegAugment, AGapLeavesOutOneContiguousSlabAndRefillsFromWhatRemains) {
  const DatasetSample s = line_cloud(200);
  SegAugmentOptions o;
  o.gap_probability = 1;
  o.gap_width = 0.1;
  int gaps = 0;
  for (std::uint64_t seed = 1; seed <= 20; ++seed) {
    DatasetRng rng(seed);
    std::vector<float> xyz(200 * 3);
    std::vector<std::uint8_t> labels(200);
    const SegAugmentCounts c = augment_seg_sample(s, 200, o, rng, xyz.data(), labels.data());
    const std::vector<int> idx = source_indices(s, xyz);
    ASSERT_EQ(std::count(idx.begin(), idx.end(), -1), 0) << seed;
    const std::set<int> seen(idx.begin(), idx.end());
    // A slab nearly along the line (|cos a| under about 0.13) would take over three quarters
    // of it, and is refused: the sample is then the whole cloud.
    if (c.gap_dropped == 0) {
      EXPECT_EQ(seen.size(), 200u) << seed;
      continue;
    }
    ++gaps;
    // Whole sample drawn from the n - dropped kept points, every one of them used.
    EXPECT_EQ(seen.size(), 200u - c.gap_dropped) << seed;
    std::vector<int> missing;
    for (int i = 0; i < 200; ++i)
      if (!seen.count(i)) missing.push_back(i);
    ASSERT_FALSE(missing.empty());
    EXPECT_EQ(missing.back() - missing.front() + 1, static_cast<int>(missing.size()))
        << seed << ": the points left out are not one slab";
  }
  EXPECT_GE(gaps, 15);  // the refused share is about 1 in 12 for a random direction
}

TEST(SegAugment, AGapThatWouldTakeMostOfTheCloudIsNotMade) {
  const DatasetSample s = line_cloud(100, 0.05f);  // shorter than the slab is wide
  SegAugmentOptions o;
  o.gap_probability = 1;
  o.gap_width = 1.0;
  DatasetRng rng(5);
  std::vector<float> xyz(100 * 3);
  std::vector<std::uint8_t> labels(100);
  const SegAugmentCounts c = augment_seg_sample(s, 100, o, rng, xyz.data(), labels.data());
  EXPECT_EQ(c.gap_dropped, 0u);
  const std::vector<int> idx = source_indices(s, xyz);
  EXPECT_EQ(std::set<int>(idx.begin(), idx.end()).size(), 100u);
}

TEST(SegAugment, FloatingEchoesReplaceTheirShareOfPointsInsideTheBoxAsNone) {
  const DatasetSample s = line_cloud(300);
  SegAugmentOptions o;
  o.outlier_fraction = 0.25;
  DatasetRng rng(9);
  std::vector<float> xyz(64 * 3);
  std::vector<std::uint8_t> labels(64);
  const SegAugmentCounts c = augment_seg_sample(s, 64, o, rng, xyz.data(), labels.data());
  EXPECT_EQ(c.outliers, 16u);
  const std::vector<int> idx = source_indices(s, xyz);
  int echoes = 0;
  for (std::size_t p = 0; p < 64; ++p) {
    if (idx[p] >= 0) {
      EXPECT_EQ(labels[p], static_cast<std::uint8_t>(SegClass::kBody));
      continue;
    }
    ++echoes;
    EXPECT_EQ(labels[p], static_cast<std::uint8_t>(SegClass::kNone));
    EXPECT_GE(xyz[3 * p], -0.5f);
    EXPECT_LE(xyz[3 * p], 0.5f);
    EXPECT_EQ(xyz[3 * p + 1], 0.0f);  // the box is flat in y
    EXPECT_GE(xyz[3 * p + 2], 0.0f);
    EXPECT_LE(xyz[3 * p + 2], 0.1f);
  }
  EXPECT_EQ(echoes, 16);
}

TEST(SegAugment, TheSameRngStateGivesTheSameSample) {
  const DatasetSample s = line_cloud(150);
  SegAugmentOptions o;
  o.gap_probability = 0.5;
  o.outlier_fraction = 0.1;
  std::vector<float> a(50 * 3), b(50 * 3), other(50 * 3);
  std::vector<std::uint8_t> la(50), lb(50), lo(50);
  DatasetRng r1(11), r2(11), r3(12);
  augment_seg_sample(s, 50, o, r1, a.data(), la.data());
  augment_seg_sample(s, 50, o, r2, b.data(), lb.data());
  augment_seg_sample(s, 50, o, r3, other.data(), lo.data());
  EXPECT_EQ(a, b);
  EXPECT_EQ(la, lb);
  EXPECT_NE(a, other);
}

TEST(SegAugment, BadOptionsAreRefusedByTheirFlag) {
  EXPECT_STREQ(seg_augment_error({}), "");
  SegAugmentOptions o;
  o.gap_probability = 1.5;
  EXPECT_NE(std::string(seg_augment_error(o)).find("--gap-prob"), std::string::npos);
  o = {};
  o.gap_width = 0;
  EXPECT_NE(std::string(seg_augment_error(o)).find("--gap-width"), std::string::npos);
  o = {};
  o.outlier_fraction = 0.6;
  EXPECT_NE(std::string(seg_augment_error(o)).find("--outliers"), std::string::npos);
}
