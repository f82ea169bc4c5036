#include "pipeline/voxel/voxel_hash.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <limits>
#include <map>
#include <random>
#include <tuple>
#include <vector>

#include "pipeline/stages/voxel_hash_stage.h"
#include "pipeline/voxel/voxel_snapshot.h"

using namespace echosight;

TEST(VoxelHash, KeysRoundTripIncludingNegative) {
  for (std::int64_t v : {0LL, 1LL, -1LL, 123456LL, -1048576LL, 1048575LL}) {
    std::uint64_t k;
    ASSERT_TRUE(VoxelHash::pack_key(v, -v / 2, v / 3, &k));
    std::int64_t a, b, c;
    VoxelHash::unpack_key(k, &a, &b, &c);
    EXPECT_EQ(a, v);
    EXPECT_EQ(b, -v / 2);
    EXPECT_EQ(c, v / 3);
  }
  std::uint64_t k;
  EXPECT_FALSE(VoxelHash::pack_key(1 << 20, 0, 0, &k));
}

TEST(VoxelHash, AccumulatesMeanCountIntensityAndFrames) {
  VoxelHash h(1024, 0.001, 0.75);
  EXPECT_EQ(h.insert(0.0101f, 0.0202f, -0.0003f, 10, 3), VoxelHash::Insert::kNew);
  EXPECT_EQ(h.insert(0.0105f, 0.0206f, -0.0007f, 30, 9), VoxelHash::Insert::kUpdated);
  EXPECT_EQ(h.insert(0.0111f, 0.0202f, 0.0f, 5, 10), VoxelHash::Insert::kNew) << "next voxel in x";
  ASSERT_EQ(h.size(), 2u);
  const Voxel* v = h.find(0.0102f, 0.0201f, -0.0005f);
  ASSERT_NE(v, nullptr);
  EXPECT_EQ(v->count, 2u);
  EXPECT_NEAR(v->mean[0], 0.0103, 1e-6);
  EXPECT_NEAR(v->mean[2], -0.0005, 1e-6);
  EXPECT_FLOAT_EQ(v->intensity_max, 30);
  EXPECT_FLOAT_EQ(v->intensity_mean(), 20);
  EXPECT_EQ(v->first_frame, 3u);
  EXPECT_EQ(v->last_frame, 9u);
}

TEST(VoxelHash, FullTableRefusesNewVoxelsButUpdatesOldOnes) {
  VoxelHash h(64, 0.001, 0.5);  // 32 voxels at most
  EXPECT_EQ(h.max_voxels(), 32u);
  for (int i = 0; i < 40; ++i) h.insert(i * 0.001f + 0.0005f, 0, 0, 1, 0);
  EXPECT_EQ(h.size(), 32u);
  EXPECT_EQ(h.refused_full(), 8u);
  EXPECT_EQ(h.insert(0.0005f, 0, 0, 1, 1), VoxelHash::Insert::kUpdated);
}

TEST(VoxelHash, NonFiniteAndFarPointsAreCountedNotInserted) {
  VoxelHash h(64, 0.001, 0.75);
  const float nan = std::numeric_limits<float>::quiet_NaN();
  EXPECT_EQ(h.insert(nan, 0, 0, 1, 0), VoxelHash::Insert::kOutOfRange);
  EXPECT_EQ(h.insert(std::numeric_limits<float>::infinity(), 0, 0, 1, 0),
            VoxelHash::Insert::kOutOfRange);
  EXPECT_EQ(h.insert(5000.0f, 0, 0, 1, 0), VoxelHash::Insert::kOutOfRange);
  EXPECT_EQ(h.size(), 0u);
  EXPECT_EQ(h.out_of_range(), 3u);
}

TEST(VoxelHash, RandomPointsMatchAReferenceBinning) {
  VoxelHash h(1 << 16, 0.002, 0.75);
  std::mt19937 rng(3);
  std::uniform_real_distribution<float> u(-0.05f, 0.05f);
  std::map<std::tuple<long, long, long>, int> ref;
  for (int i = 0; i < 20000; ++i) {
    const float x = u(rng), y = u(rng), z = u(rng);
    h.insert(x, y, z, 1, 0);
    ref[{std::lround(std::floor(x / 0.002f)), std::lround(std::floor(y / 0.002f)),
         std::lround(std::floor(z / 0.002f))}]++;
  }
  EXPECT_EQ(h.size(), ref.size());
  std::uint64_t total = 0;
  for (std::size_t i = 0; i < h.size(); ++i) total += h.stored(i).count;
  EXPECT_EQ(total, 20000u);
}

// The key uses its own floor (no libm call); it must agree with std::floor on the same product
// everywhere a key can be made: exact multiples, both zeros, one ulp either side of a boundary,
// negatives, and the edge of the key range.
TEST(VoxelHash, KeysAtVoxelBoundariesMatchStdFloor) {
  const float inv = static_cast<float>(1.0 / 0.001);
  std::vector<float> xs = {0.0f,  -0.0f,  0.001f, -0.001f, 0.0005f, -0.0005f, 1e-9f,   -1e-9f,
                           0.25f, -0.25f, 3.0f,   -3.0f,   1000.0f, -1000.0f, 1048.5f, -1048.5f};
  for (int k = -40; k <= 40; ++k) {
    const float b = static_cast<float>(k) / inv;  // near a voxel boundary
    xs.push_back(b);
    xs.push_back(std::nextafter(b, 1e9f));
    xs.push_back(std::nextafter(b, -1e9f));
  }
  for (const float x : xs) {
    VoxelHash h(64, 0.001, 0.75);
    ASSERT_EQ(h.insert(x, -x, 0.5f * x, 1, 0), VoxelHash::Insert::kNew) << "x = " << x;
    std::int64_t ix, iy, iz;
    VoxelHash::unpack_key(h.stored(0).key, &ix, &iy, &iz);
    EXPECT_EQ(ix, static_cast<std::int64_t>(std::floor(x * inv))) << "x = " << x;
    EXPECT_EQ(iy, static_cast<std::int64_t>(std::floor(-x * inv))) << "y = " << -x;
    EXPECT_EQ(iz, static_cast<std::int64_t>(std::floor(0.5f * x * inv))) << "z = " << 0.5f * x;
  }
}

TEST(VoxelSnapshotExchange, CopiesOnlyWhenAskedAndKeepsTheHeldBuffer) {
  VoxelHash h(256, 0.001, 0.75);
  VoxelSnapshotExchange x(h.max_voxels());
  h.insert(0.0005f, 0, 0, 1, 0);
  EXPECT_FALSE(x.serve(h, 1)) << "no request, no copy";
  EXPECT_EQ(x.latest(), nullptr);
  x.request();
  EXPECT_TRUE(x.serve(h, 1));
  const VoxelSnapshot* s1 = x.latest();
  ASSERT_NE(s1, nullptr);
  EXPECT_EQ(s1->count, 1u);
  h.insert(0.0015f, 0, 0, 1, 1);
  EXPECT_FALSE(x.serve(h, 2));
  EXPECT_EQ(x.latest()->count, 1u) << "the reader's snapshot does not change under it";
  x.request();
  EXPECT_TRUE(x.serve(h, 2));
  EXPECT_EQ(x.latest()->count, 2u);
  EXPECT_NE(x.latest(), s1) << "the other buffer was filled";
  EXPECT_EQ(x.latest()->epoch, 2u);
}

TEST(VoxelHash, BatchInsertEqualsPointByPointInsert) {
  VoxelHash a(1 << 14, 0.001, 0.75), b(1 << 14, 0.001, 0.75);
  std::mt19937 rng(5);
  std::normal_distribution<float> g(0.0f, 0.01f);
  std::vector<PointXYZI> pts(1000);
  for (auto& p : pts) p = {g(rng), g(rng), 0.001f * g(rng), 100.0f + g(rng)};
  pts[17].x = std::numeric_limits<float>::quiet_NaN();
  for (std::uint32_t f = 0; f < 5; ++f) {
    for (const auto& p : pts) a.insert(p.x, p.y, p.z, p.intensity, f);
    const auto c = b.insert_batch(pts.data(), static_cast<std::uint32_t>(pts.size()), f);
    EXPECT_EQ(c.out_of_range, 1u);
    EXPECT_EQ(c.added + c.updated + c.out_of_range + c.refused_full, pts.size());
  }
  ASSERT_EQ(a.size(), b.size());
  for (std::size_t i = 0; i < a.size(); ++i)
    EXPECT_EQ(std::memcmp(&a.stored(i), &b.stored(i), sizeof(Voxel)), 0) << i;
}

// Issue #25 item 3: a lossless points tap (the health monitor's in an unpaced replay) holds the
// next batch back until it has room; a lossy one beside it loses and counts instead.
TEST(VoxelHashStage, ALosslessTapHoldsTheNextBatchBackUntilItHasRoom) {
  VoxelHash hash(1 << 12, 0.001, 0.75);
  SpscRing<PointBatchMsg> in(8), lossless(2), lossy(2);
  VoxelHashStage stage(&hash, &in);
  stage.add_tap(&lossless, true);
  stage.add_tap(&lossy);
  for (int i = 0; i < 4; ++i) {
    PointBatchMsg* b = in.claim();
    ASSERT_NE(b, nullptr);
    b->header.frame_seq = static_cast<std::uint64_t>(i);
    b->header.count = 1;
    b->points[0] = {0.001f * static_cast<float>(i), 0, 0, 10, 0};
    in.publish();
  }
  EXPECT_EQ(stage.step(), Stage::Step::kWorked);
  EXPECT_EQ(stage.step(), Stage::Step::kWorked);
  EXPECT_EQ(stage.step(), Stage::Step::kIdle) << "the lossless tap is full";
  EXPECT_EQ(stage.batches(), 2u);
  EXPECT_EQ(in.size(), 2u);
  lossless.pop();
  EXPECT_EQ(stage.step(), Stage::Step::kWorked);
  EXPECT_EQ(stage.batches(), 3u);
  EXPECT_EQ(lossless.front()->header.frame_seq, 1u) << "in order, none lost";
  EXPECT_EQ(*stage.tap_misses(&lossless), 0u);
  EXPECT_EQ(*stage.tap_misses(&lossy), 1u) << "the lossy tap lost the third";
}
