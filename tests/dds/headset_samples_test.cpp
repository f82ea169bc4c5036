// The headset's handling of samples from the domain (pipeline/headset/headset_samples.h,
// headset_scene.h): anything a participant publishes is outside input.
#include "pipeline/headset/headset_samples.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <limits>
#include <string>

#include "pipeline/headset/headset_scene.h"

using namespace echosight;

namespace headset_samples_test {

TEST(HeadsetSamples, StatusLineStaysJsonForAnySample) {
  char name0[] = "a\"b\\c\x01 d";
  char name1[] = "frames.stream_breaks";
  echosight_msg_dds__Counter_ counters[2] = {{name0, 7}, {name1, 2}};
  char frame_id[] = "";
  echosight_msg_dds__PipelineStatus_ s{};
  s.header.frame_id = frame_id;
  s.frames_in = 12;
  s.end_to_end_p99_us = std::numeric_limits<double>::quiet_NaN();
  s.end_to_end_max_us = std::numeric_limits<double>::infinity();
  s.inference_budget_used = 0.25;
  s.counters._buffer = counters;
  s.counters._length = 2;
  s.counters._maximum = 2;
  std::FILE* f = std::tmpfile();
  ASSERT_NE(f, nullptr);
  headset::write_status_line(f, s);
  std::rewind(f);
  char buf[2048] = "";
  ASSERT_NE(std::fgets(buf, sizeof buf, f), nullptr);
  std::fclose(f);
  const std::string line = buf;
  EXPECT_NE(line.find(R"("a\"b\\c\u0001 d": 7)"), std::string::npos) << line;
  EXPECT_NE(line.find(R"("frames.stream_breaks": 2)"), std::string::npos) << line;
  EXPECT_NE(line.find(R"("end_to_end_p99_us": null)"), std::string::npos) << line;
  EXPECT_NE(line.find(R"("end_to_end_max_us": null)"), std::string::npos) << line;
  EXPECT_NE(line.find(R"("inference_budget_used": 0.2500)"), std::string::npos) << line;
  EXPECT_EQ(line.find("nan"), std::string::npos) << line;
  EXPECT_EQ(line.back(), '\n');
}

TEST(HeadsetSamples, AZeroOrNonFiniteQuaternionGivesTheIdentityRotation) {
  geometry_msgs_msg_dds__Pose_ p{};
  p.position.x = 0.5;
  for (double w : {0.0, std::numeric_limits<double>::quiet_NaN()}) {
    p.orientation.w = w;
    const Eigen::Isometry3d t = headset::pose_from(p);
    EXPECT_TRUE(t.linear().isIdentity()) << w;
    EXPECT_EQ(t.translation().x(), 0.5);
  }
  p.orientation.w = 2.0;  // not unit: normalised
  EXPECT_TRUE(headset::pose_from(p).linear().isIdentity(1e-12));
  p.orientation.w = 0;
  p.orientation.z = 3.0;  // 180 degrees about z
  EXPECT_NEAR(headset::pose_from(p).linear()(0, 0), -1.0, 1e-12);
}

// A cloud whose width x height x point_step passes 2^64 must not pass the size check.
TEST(HeadsetSamples, ACloudClaimingMorePointsThanItsDataIsMalformed) {
  char x[] = "x", y[] = "y", z[] = "z", frame_id[] = "";
  sensor_msgs_msg_dds__PointField_ fields[3] = {
      {x, 0, sensor_msgs_msg_dds__PointField__FLOAT32, 1},
      {y, 4, sensor_msgs_msg_dds__PointField__FLOAT32, 1},
      {z, 8, sensor_msgs_msg_dds__PointField__FLOAT32, 1}};
  std::uint8_t data[12] = {};
  sensor_msgs_msg_dds__PointCloud2_ c{};
  c.header.frame_id = frame_id;
  c.fields._buffer = fields;
  c.fields._length = c.fields._maximum = 3;
  c.data._buffer = data;
  c.data._length = c.data._maximum = sizeof data;
  // More points than 12 bytes hold.
  c.width = 0xffffffffu;
  c.height = 0x00000001u;
  c.point_step = 0x00010000u;
  headset::HeadsetScene scene;
  scene.on_scene(c);
  scene.on_frame(c);
  EXPECT_EQ(scene.malformed(), 2u);
  EXPECT_EQ(scene.scene_size(), 0u);
  c.width = 0x80000000u;
  c.height = 0x80000000u;
  c.point_step = 16;  // 2^62 x 16 = 2^66: wraps to 0 in 64 bits
  scene.on_scene(c);
  EXPECT_EQ(scene.malformed(), 3u);
  c.width = 1;
  c.height = 1;
  c.point_step = 12;
  scene.on_scene(c);
  EXPECT_EQ(scene.malformed(), 3u);
  EXPECT_EQ(scene.scene_size(), 1u);
}

}  // namespace headset_samples_test
