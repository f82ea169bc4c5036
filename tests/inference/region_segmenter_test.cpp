// The worker's compute step: labels of a region come from the kernel's labels of its samples.
#include "inference/region_segmenter.h"

#include <gtest/gtest.h>

#include <random>

#include "inference/dataset/procedural_shapes.h"
#include "inference/dataset/scene.h"
#include "inference/seg_classes.h"
#include "tests/inference/positional_weights.h"

using namespace echosight::seg;

using echosight::seg::test_support::positional_weights;

TEST(RegionSegmenter, EveryPointGetsItsNearestSamplesLabel) {
  std::string error;
  auto kernel = PointNetKernel::load(positional_weights(), &error);
  ASSERT_TRUE(kernel) << error;
  RegionSegmenter seg(std::move(kernel), 20000);
  std::mt19937 g(1);
  std::uniform_real_distribution<float> u(-1, 1);
  std::vector<float> xyz(3 * 12000);
  for (auto& v : xyz) v = u(g);
  std::vector<std::uint8_t> labels(12000);
  ASSERT_TRUE(seg.segment(xyz.data(), 12000, labels.data()));
  // Points well away from x = 0 must be labelled by their side (1: x > 0, 2: x < 0).
  int checked = 0;
  for (std::size_t i = 0; i < 12000; ++i) {
    if (std::fabs(xyz[3 * i]) < 0.2f) continue;
    EXPECT_EQ(labels[i], xyz[3 * i] > 0 ? 1 : 2) << i;
    ++checked;
  }
  EXPECT_GT(checked, 5000);
  EXPECT_FALSE(seg.segment(xyz.data(), 0, labels.data()));
  EXPECT_FALSE(seg.segment(xyz.data(), 20001, labels.data()));
}
