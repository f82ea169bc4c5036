// VoxelLabels: the newest segmentation's labels looked up by voxel key (issue #23).
#include "pipeline/voxel/voxel_labels.h"

#include <gtest/gtest.h>

#include <vector>

using namespace echosight;

TEST(VoxelLabels, LooksUpByKeyAndForgetsTheLastAssignment) {
  VoxelLabels v(1000);
  EXPECT_EQ(v.label_of(42), 0) << "nothing assigned yet";
  std::vector<std::uint64_t> keys;
  std::vector<std::uint8_t> labels;
  // Keys that collide in the low bits (multiples of 1 << 20) and a few ordinary ones.
  for (std::uint64_t i = 0; i < 600; ++i) {
    keys.push_back(i % 2 ? (i << 20) : i * 7 + 1);
    labels.push_back(static_cast<std::uint8_t>(i % 8));
  }
  v.assign(keys.data(), labels.data(), keys.size());
  EXPECT_EQ(v.size(), 600u);
  for (std::size_t i = 0; i < keys.size(); ++i) EXPECT_EQ(v.label_of(keys[i]), labels[i]) << i;
  EXPECT_EQ(v.label_of(3), 0) << "a key not assigned";
  // A second assignment replaces the first entirely: keys only in the first read 0.
  const std::uint64_t k2[] = {keys[1], 99999};
  const std::uint8_t l2[] = {5, 6};
  v.assign(k2, l2, 2);
  EXPECT_EQ(v.size(), 2u);
  EXPECT_EQ(v.label_of(keys[1]), 5);
  EXPECT_EQ(v.label_of(99999), 6);
  EXPECT_EQ(v.label_of(keys[3]), 0);
  // A repeated key counts once; the last label wins.
  const std::uint64_t k3[] = {7, 7};
  const std::uint8_t l3[] = {1, 2};
  v.assign(k3, l3, 2);
  EXPECT_EQ(v.size(), 1u);
  EXPECT_EQ(v.label_of(7), 2);
}

TEST(VoxelLabels, MoreKeysThanRoomAreLeftOut) {
  VoxelLabels v(4);
  const std::uint64_t k[] = {1, 2, 3, 4, 5, 6};
  const std::uint8_t l[] = {1, 1, 1, 1, 1, 1};
  v.assign(k, l, 6);
  EXPECT_EQ(v.size(), 4u);
  EXPECT_EQ(v.label_of(4), 1);
  EXPECT_EQ(v.label_of(5), 0);
}
