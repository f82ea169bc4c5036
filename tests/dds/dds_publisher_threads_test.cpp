// The publisher stage inside a running pipeline, in one process (so ThreadSanitizer sees the
// publisher thread, the voxel hash stage feeding its tap and exchange, and the main thread
// reading counters): every batch the hash stage inserted is either published or counted as
// skipped, a subscriber in the same process receives them in order, and the final scene carries
// the whole map.
#include <gtest/gtest.h>

#include <chrono>
#include <cstring>
#include <thread>

#include "pipeline/apps/dds_output.h"
#include "pipeline/apps/source_factory.h"
#include "pipeline/config/config.h"
#include "pipeline/dds/point_layout.h"
#include "pipeline/dds/wall_clock.h"
#include "pipeline/graph/pipeline.h"
#include "tests/dds/child_process.h"

using namespace echosight;
using namespace echosight::dds;

TEST(DdsPublisherThreads, EveryBatchIsPublishedOrCountedAndArrivesInOrder) {
  (void)echosight::test::fresh_dir;  // links the helper that sets CYCLONEDDS_URI
  setenv("CYCLONEDDS_URI", "file://" ECHOSIGHT_DDS_PROFILE, 1);
  ConfigResult cr = load_config("");
  ASSERT_TRUE(cr.errors.empty());
  Config cfg = cr.config;
  cfg.sim.fps = 60;
  // Stopped by frame count, not by time: a sanitizer build on a busy machine may need far
  // longer than real time for the same frames (the wall-clock limit only catches a hang).
  constexpr std::uint64_t kFramesWanted = 120;  // 2 s of the 60 frames/s scan
  cfg.run.duration_s = 200;
  cfg.dds.enabled = true;
  cfg.dds.domain_id = 18;
  cfg.dds.scene_rate_hz = 5;
  cfg.dds.status_rate_hz = 5;

  Participant p(18);
  Topic frame_t(p, &sensor_msgs_msg_dds__PointCloud2__desc, kFramePointsTopic);
  Topic scene_t(p, &sensor_msgs_msg_dds__PointCloud2__desc, kSceneTopic);
  Reader<sensor_msgs_msg_dds__PointCloud2_> frames(p, frame_t, frame_points_qos(4096));
  Reader<sensor_msgs_msg_dds__PointCloud2_> scenes(p, scene_t, scene_qos());

  Sources s = make_sources(cfg);
  Pipeline pipeline(cfg, std::move(s.frames), std::move(s.poses), /*pace=*/true,
                    /*realtime=*/false);
  cfg.dds.match_wait_s = 10;
  DdsOutput out(cfg, &pipeline);
  pipeline.start();
  std::uint64_t received = 0, out_of_order = 0, last_scene_points = 0;
  // The evidence map's confidence (issue #22): every frame point carries its voxel's, in
  // (0, 1]; every scene voxel is an output voxel, at or above the threshold (p >= 0.5).
  std::uint64_t frame_conf_bad = 0, scene_conf_bad = 0, frame_points = 0;
  int frame_conf_offset = -2, scene_conf_offset = -2;
  const auto confidences = [](const sensor_msgs_msg_dds__PointCloud2_& c, int offset, float lo,
                              std::uint64_t* bad) {
    for (std::uint32_t i = 0; offset >= 0 && i < c.width; ++i) {
      float v;
      std::memcpy(&v, c.data._buffer + i * c.point_step + offset, 4);
      if (!(v >= lo && v <= 1.0f)) ++*bad;
    }
  };
  TimeNs last = 0;
  auto drain = [&] {
    frames.take_each([&](const sensor_msgs_msg_dds__PointCloud2_& c, const dds_sample_info_t&) {
      const TimeNs t = from_ros_time(c.header.stamp);
      if (received && t <= last) ++out_of_order;
      last = t;
      ++received;
      frame_conf_offset = field_offset(c, "confidence", sensor_msgs_msg_dds__PointField__FLOAT32);
      confidences(c, frame_conf_offset, 1e-6f, &frame_conf_bad);
      frame_points += c.width;
    });
    scenes.take_each([&](const sensor_msgs_msg_dds__PointCloud2_& c, const dds_sample_info_t&) {
      last_scene_points = c.width;
      scene_conf_offset = field_offset(c, "confidence", sensor_msgs_msg_dds__PointField__FLOAT32);
      confidences(c, scene_conf_offset, 0.5f, &scene_conf_bad);
    });
  };
  const TimeNs t0 = monotonic_ns();
  while (!pipeline.finished()) {
    drain();
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
    pipeline.publish_status();  // the main thread samples counters while stages run
    if (pipeline.frame_totals().used >= kFramesWanted ||
        seconds_from_ns(monotonic_ns() - t0) > cfg.run.duration_s)
      pipeline.request_stop();
  }
  pipeline.join();
  for (int i = 0; i < 100; ++i) {
    drain();
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  const auto& pub = out.publisher();
  const std::uint64_t used = pipeline.frame_totals().used;
  EXPECT_GE(used, kFramesWanted) << "the run hit its wall-clock limit";
  EXPECT_EQ(pub.batches_published() + pipeline.hash_stage().tap_full(), used);
  EXPECT_EQ(pub.write_errors(), 0u);
  EXPECT_EQ(received, pub.batches_published());
  EXPECT_EQ(out_of_order, 0u);
  EXPECT_GE(pub.scenes_published(), 2u);
  EXPECT_EQ(last_scene_points, pipeline.hash().output_size())
      << "the final scene is the whole map's output";
  EXPECT_EQ(frame_conf_offset, 16);
  EXPECT_EQ(scene_conf_offset, 24);
  EXPECT_GT(frame_points, 1000u);
  EXPECT_EQ(frame_conf_bad, 0u);
  EXPECT_EQ(scene_conf_bad, 0u);
}
