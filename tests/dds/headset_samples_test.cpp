// The headset's handling of samples from the domain (pipeline/headset/headset_samples.h,
// headset_scene.h): anything a participant publishes is outside input.
#include "pipeline/headset/headset_samples.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <functional>
#include <limits>
#include <string>

#include "pipeline/headset/headset_scene.h"
#include "tests/dds/child_process.h"
#include "tests/dds/headset_test_clouds.h"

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

// Each way a point cloud can disagree with itself, on every cloud topic the headset reads: the
// sample is counted as malformed on its topic and skipped, and what was kept before stays.
TEST(HeadsetSamples, MalformedCloudsAreCountedPerTopicAndSkipped) {
  using Breaker = std::function<void(test::OwnedCloud&)>;
  const float nan = std::numeric_limits<float>::quiet_NaN();
  const std::vector<std::pair<const char*, Breaker>> breakers = {
      {"no z field", [](test::OwnedCloud& c) { c.fields.erase(c.fields.begin() + 2); }},
      {"x not float32",
       [](test::OwnedCloud& c) { c.fields[0].datatype = sensor_msgs_msg_dds__PointField__UINT32; }},
      {"point_step too small for its fields", [](test::OwnedCloud& c) { c.msg.point_step = 8; }},
      {"point_step 0", [](test::OwnedCloud& c) { c.msg.point_step = 0; }},
      {"truncated data", [](test::OwnedCloud& c) { c.data.resize(c.data.size() - 1); }},
      {"data longer than the points",
       [](test::OwnedCloud& c) { c.data.resize(c.data.size() + 16); }},
      {"width x height wraps",
       [](test::OwnedCloud& c) { c.msg.width = 0xffffffffu, c.msg.height = 0xffffffffu; }},
      {"big-endian", [](test::OwnedCloud& c) { c.msg.is_bigendian = true; }},
      {"NaN x",
       [nan](test::OwnedCloud& c) { std::memcpy(c.data.data() + c.msg.point_step, &nan, 4); }},
      {"infinite z",
       [](test::OwnedCloud& c) {
         const float inf = std::numeric_limits<float>::infinity();
         std::memcpy(c.data.data() + 8, &inf, 4);
       }},
  };
  auto scene_pts = [] {
    return std::vector<dds::ScenePoint>{{0.1f, 0.2f, 0.3f, 100.f, 1, 2, 0.9f},
                                        {0.2f, 0.2f, 0.3f, 100.f, 1, 3, 0.9f}};
  };
  auto seg_pts = [] {
    return std::vector<dds::LabelPoint>{{0.1f, 0.2f, 0.3f, 2}, {0.2f, 0.2f, 0.3f, 3}};
  };
  auto done_pts = [] {
    return std::vector<dds::CompletedPoint>{{0.1f, 0.2f, 0.3f, 2, 1, {}},
                                            {0.2f, 0.2f, 0.3f, 3, 0, {}}};
  };
  headset::HeadsetScene s;
  // One good sample of each first: it must survive every bad one.
  ASSERT_TRUE(s.on_scene(test::scene_cloud(scene_pts())->msg));
  ASSERT_TRUE(s.on_segmentation(test::label_cloud(seg_pts())->msg));
  test::OwnedCompleted good;
  good.add(1, 2, test::completed_cloud(done_pts()));
  ASSERT_TRUE(s.on_completed(good.sync()));
  std::uint64_t n = 0;
  for (const auto& [what, brk] : breakers) {
    SCOPED_TRACE(what);
    ++n;
    auto scene = test::scene_cloud(scene_pts());
    brk(*scene);
    EXPECT_FALSE(s.on_scene(scene->sync()));
    auto frame = test::scene_cloud(scene_pts());
    brk(*frame);
    EXPECT_FALSE(s.on_frame(frame->sync()));
    auto seg = test::label_cloud(seg_pts());
    brk(*seg);
    EXPECT_FALSE(s.on_segmentation(seg->sync()));
    // A completed object sample with one good and one broken object is skipped whole.
    test::OwnedCompleted done;
    done.add(1, 2, test::completed_cloud(done_pts()));
    auto bad = test::completed_cloud(done_pts());
    brk(*bad);
    done.add(2, 2, std::move(bad));
    EXPECT_FALSE(s.on_completed(done.sync()));
    EXPECT_EQ(s.malformed_scenes(), n);
    EXPECT_EQ(s.malformed_frames(), n);
    EXPECT_EQ(s.malformed_segmentations(), n);
    EXPECT_EQ(s.malformed_completions(), n);
  }
  EXPECT_EQ(s.malformed(), 4 * n);
  EXPECT_EQ(s.scenes(), 1u);
  EXPECT_EQ(s.scene_size(), 2u);
  EXPECT_EQ(s.frames(), 0u);
  EXPECT_EQ(s.segmentation_size(), 2u);
  EXPECT_EQ(s.completed().size(), 2u);
  EXPECT_EQ(s.completions(), 1u);
}

TEST(HeadsetSamples, ADetectedObjectWithANonFiniteOrNegativeBoxIsMalformed) {
  headset::HeadsetScene s;
  test::OwnedDetected good;
  good.add(1, 2, 0.8f, 0.1, 0.2, 0.0, 0.1, 0.1, 0.05);
  ASSERT_TRUE(s.on_detected(good.sync()));
  const double nan = std::numeric_limits<double>::quiet_NaN();
  for (int k = 0; k < 7; ++k) {
    test::OwnedDetected d;
    d.add(1, 2, 0.8f, 0.1, 0.2, 0.0, 0.1, 0.1, 0.05);
    double* field[6] = {&d.objects[0].centroid.x, &d.objects[0].centroid.y,
                        &d.objects[0].centroid.z, &d.objects[0].extent.x,
                        &d.objects[0].extent.y,   &d.objects[0].extent.z};
    if (k < 6)
      *field[k] = k < 3 ? nan : -0.01;
    else
      d.objects[0].score = std::numeric_limits<float>::infinity();
    EXPECT_FALSE(s.on_detected(d.sync())) << k;
  }
  EXPECT_EQ(s.malformed_detections(), 7u);
  ASSERT_EQ(s.objects().size(), 1u);
  EXPECT_FLOAT_EQ(s.objects()[0].centre.x(), 0.1f);
  // An empty sequence is a valid "no object now".
  test::OwnedDetected none;
  EXPECT_TRUE(s.on_detected(none.sync()));
  EXPECT_TRUE(s.objects().empty());
}

// The completed points keep their part label and measured flag; completed.ply holds them.
TEST(HeadsetSamples, CompletedPointsKeepLabelAndMeasuredFlagIntoCompletedPly) {
  headset::HeadsetScene s;
  test::OwnedCompleted c;
  c.add(5, 1,
        test::completed_cloud(std::vector<dds::CompletedPoint>{{0.1f, 0.2f, 0.3f, 1, 1, {}},
                                                               {0.4f, 0.5f, 0.6f, 2, 0, {}},
                                                               {0.7f, 0.8f, 0.9f, 99, 0, {}}}));
  ASSERT_TRUE(s.on_completed(c.sync()));
  ASSERT_EQ(s.completed().size(), 3u);
  EXPECT_EQ(s.completed_inferred(), 2u);
  EXPECT_EQ(s.completed_objects(), 1u);
  EXPECT_TRUE(s.completed()[0].measured);
  EXPECT_FALSE(s.completed()[1].measured);
  EXPECT_EQ(s.completed()[1].label, 2u);
  EXPECT_EQ(s.completed()[2].label, 99u);  // kept; drawn as unknown
  EXPECT_EQ(s.completed()[2].object, 5u);
  const std::string path = test::fresh_dir("completed_ply") + "/completed.ply";
  s.write_completed_ply(path);
  std::ifstream f(path, std::ios::binary);
  std::string line, header;
  while (std::getline(f, line) && line != "end_header") header += line + "\n";
  EXPECT_NE(header.find("element vertex 3\n"), std::string::npos) << header;
  EXPECT_NE(header.find("property uint label\nproperty uchar measured\n"), std::string::npos)
      << header;
  char v[3][17];
  f.read(&v[0][0], sizeof v);
  ASSERT_TRUE(f) << "3 vertices of 17 bytes";
  EXPECT_EQ(f.peek(), EOF);
  float x;
  std::uint32_t label;
  std::memcpy(&x, v[1], 4);
  std::memcpy(&label, v[1] + 12, 4);
  EXPECT_FLOAT_EQ(x, 0.4f);
  EXPECT_EQ(label, 2u);
  EXPECT_EQ(v[1][16], 0);
  EXPECT_EQ(v[0][16], 1);
  // A cloud without the measured field says nothing was measured: all inferred; without a
  // label field the object's label stands.
  test::OwnedCompleted bare;
  auto cloud = test::completed_cloud(std::vector<dds::CompletedPoint>{{0, 0, 0, 3, 1, {}}});
  cloud->fields.resize(3);  // x y z only
  bare.add(6, 4, std::move(cloud));
  ASSERT_TRUE(s.on_completed(bare.sync()));
  ASSERT_EQ(s.completed().size(), 1u);
  EXPECT_FALSE(s.completed()[0].measured);
  EXPECT_EQ(s.completed()[0].label, 4u);
}

}  // namespace headset_samples_test
