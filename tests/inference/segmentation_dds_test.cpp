// The worker's results on DDS, in one process: a pipeline on the quick simulated scan with the
// DDS output and the worker (positional weights); a subscriber receives the labelled region on
// rt/echosight/segmentation and the object on rt/echosight/detected_objects.
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <thread>

#include "pipeline/apps/dds_output.h"
#include "pipeline/apps/segmentation_output.h"
#include "pipeline/apps/source_factory.h"
#include "pipeline/dds/point_layout.h"
#include "tests/completion/mvpcc_test_weights.h"
#include "tests/inference/positional_weights.h"
#include "tests/unit/test_scans.h"

using namespace echosight;
using namespace echosight::dds;
namespace fs = std::filesystem;

namespace {

constexpr double kNoMissBudgetS = 3600;  // the config's largest (pipeline/config/config.cpp)

// The quick simulated scan, unpaced, published on DDS domain `domain`, with the segmentation
// worker on the weight file `weights`.
Config worker_config(int domain, const fs::path& weights) {
  setenv("CYCLONEDDS_URI", "file://" ECHOSIGHT_DDS_PROFILE, 1);
  ConfigResult cr = load_config("");
  EXPECT_TRUE(cr.errors.empty());
  Config cfg = cr.config;
  cfg.sim = test::quick_scan();
  cfg.run.realtime_playback = false;
  cfg.dds.enabled = true;
  cfg.dds.domain_id = domain;
  cfg.inference.enabled = true;
  cfg.inference.weights = weights.string();
  cfg.inference.cycle_period_s = 0.05;
  // These tests check the topics, not the budget: the largest budget the config allows (an hour)
  // is one no machine misses, so the worker's last cycle, on the final map, always publishes
  // (and completes) however slowly the machine runs. With 10 s budgets, one ASan run in a slow
  // spell of the VM completed nothing (2026-12-25); at the last cycle only the budget (a miss,
  // or a skip on the expected time) can stop a completion of a large enough object.
  cfg.inference.budget_s = kNoMissBudgetS;
  cfg.inference.completion.enabled = false;  // the completion test turns it on
  return cfg;
}

// Drains the readers while the pipeline runs, joins it, then keeps draining until received()
// (for up to about a second: the last samples are still in flight) and once more.
template <typename Drain, typename Received>
void drain_until_done(Pipeline& pipeline, Drain&& drain, Received&& received) {
  while (!pipeline.finished()) {
    pipeline.publish_status();
    drain();
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  pipeline.join();
  for (int i = 0; i < 100 && !received(); ++i) {
    drain();
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  drain();
}

}  // namespace

TEST(SegmentationDds, LabelsAndObjectArriveOnTheirTopics) {
  const fs::path w = fs::temp_directory_path() / "es_seg_dds_positional.esw";
  ASSERT_EQ(seg::write_weight_file(w.string(), seg::test_support::positional_weights()), "");
  const Config cfg = worker_config(21, w);

  Participant p(21);
  Topic seg_t(p, &sensor_msgs_msg_dds__PointCloud2__desc, kSegmentationTopic);
  Topic obj_t(p, &echosight_msg_dds__DetectedObjects__desc, kDetectedObjectsTopic);
  Reader<sensor_msgs_msg_dds__PointCloud2_> segs(p, seg_t, results_qos());
  Reader<echosight_msg_dds__DetectedObjects_> objs(p, obj_t, results_qos());
  Topic scene_t(p, &sensor_msgs_msg_dds__PointCloud2__desc, kSceneTopic);
  Reader<sensor_msgs_msg_dds__PointCloud2_> scenes(p, scene_t, scene_qos());

  Sources s = make_sources(cfg);
  Pipeline pipeline(cfg, std::move(s.frames), std::move(s.poses), /*pace=*/false,
                    /*realtime=*/false);
  DdsOutput out(cfg, &pipeline);
  seg::SegmentationOutput so(cfg, &pipeline, true);
  out.publisher().attach_inference(so.results());
  pipeline.start();
  std::uint32_t last_width = 0, labelled = 0, objects = 0, last_object_label = 0;
  // Issue #23: the scene carries the newest segmentation's labels (by voxel key).
  std::uint32_t scene_points = 0, scene_labelled = 0, scene_bad_label = 0;
  int label_offset = -1;
  auto drain = [&] {
    segs.take_each([&](const sensor_msgs_msg_dds__PointCloud2_& c, const dds_sample_info_t&) {
      last_width = c.width;
      label_offset = field_offset(c, "label", sensor_msgs_msg_dds__PointField__UINT32);
      labelled = 0;
      for (std::uint32_t i = 0; label_offset >= 0 && i < c.width; ++i) {
        std::uint32_t l;
        std::memcpy(&l, c.data._buffer + i * c.point_step + label_offset, 4);
        labelled += l != 0;
      }
    });
    objs.take_each([&](const echosight_msg_dds__DetectedObjects_& o, const dds_sample_info_t&) {
      objects = o.objects._length;
      if (objects) last_object_label = o.objects._buffer[0].label;
    });
    scenes.take_each([&](const sensor_msgs_msg_dds__PointCloud2_& c, const dds_sample_info_t&) {
      const int off = field_offset(c, "label", sensor_msgs_msg_dds__PointField__UINT32);
      if (off < 0 || c.width == 0) return;
      scene_points = c.width;
      scene_labelled = scene_bad_label = 0;
      for (std::uint32_t i = 0; i < c.width; ++i) {
        std::uint32_t l;
        std::memcpy(&l, c.data._buffer + i * c.point_step + off, 4);
        scene_labelled += l != 0;
        scene_bad_label += l >= 8;
      }
    });
  };
  drain_until_done(pipeline, drain, [&] { return last_width != 0; });
  ASSERT_GT(scene_points, 0u) << "no scene received";
  EXPECT_GT(scene_labelled, 0u) << "the scene's label field stayed 0";
  EXPECT_EQ(scene_bad_label, 0u);
  EXPECT_GE(so.worker().published(), 1u);
  EXPECT_EQ(out.publisher().segmentations_published(), so.worker().published());
  EXPECT_EQ(out.publisher().write_errors(), 0u);
  ASSERT_GT(last_width, 0u) << "no segmentation sample received";
  EXPECT_EQ(label_offset, 12);
  EXPECT_GT(labelled, 0u);
  EXPECT_EQ(objects, 1u);
  EXPECT_TRUE(last_object_label == 1 || last_object_label == 2) << last_object_label;
}

// With inference.completion on (test weights, 32 x 32 views): the completed object arrives on
// rt/echosight/completed_objects as an x y z cloud, with the detected object's id and label.
TEST(SegmentationDds, CompletedObjectArrivesOnItsTopic) {
  const fs::path w = fs::temp_directory_path() / "es_seg_dds_positional_c.esw";
  const fs::path g = fs::temp_directory_path() / "es_seg_dds_generator.esw";
  ASSERT_EQ(seg::write_weight_file(w.string(), seg::test_support::positional_weights()), "");
  ASSERT_EQ(seg::write_weight_file(g.string(), completion::test_support::mvpcc_test_weights(
                                                   completion::MvpccSpec{32, 8, 3, 4})),
            "");
  Config cfg = worker_config(22, w);
  cfg.inference.completion.enabled = true;
  cfg.inference.completion.weights = g.string();
  cfg.inference.completion.budget_s = kNoMissBudgetS;

  Participant p(22);
  Topic done_t(p, &echosight_msg_dds__CompletedObjects__desc, kCompletedObjectsTopic);
  Topic obj_t(p, &echosight_msg_dds__DetectedObjects__desc, kDetectedObjectsTopic);
  Reader<echosight_msg_dds__CompletedObjects_> done(p, done_t, results_qos());
  Reader<echosight_msg_dds__DetectedObjects_> objs(p, obj_t, results_qos());
  Topic cloud_t(p, &sensor_msgs_msg_dds__PointCloud2__desc, kCompletedObjectTopic);
  Reader<sensor_msgs_msg_dds__PointCloud2_> clouds(p, cloud_t, results_qos());

  Sources s = make_sources(cfg);
  Pipeline pipeline(cfg, std::move(s.frames), std::move(s.poses), /*pace=*/false,
                    /*realtime=*/false);
  DdsOutput out(cfg, &pipeline);
  seg::SegmentationOutput so(cfg, &pipeline, true);
  out.publisher().attach_inference(so.results());
  pipeline.start();
  std::uint32_t samples = 0, width = 0, label = 0, id = 0, detected_label = 0, step = 0;
  std::uint32_t measured = 0, inferred = 0, bad_flag = 0, cloud_width = 0, cloud_samples = 0;
  int x_offset = -1, z_offset = -1, label_offset = -1, measured_offset = -1;
  bool finite = true;
  auto drain = [&] {
    done.take_each([&](const echosight_msg_dds__CompletedObjects_& m, const dds_sample_info_t&) {
      ++samples;
      if (m.objects._length != 1) return;
      const echosight_msg_dds__CompletedObject_& o = m.objects._buffer[0];
      const sensor_msgs_msg_dds__PointCloud2_& c = o.points;
      width = c.width;
      label = o.label;
      id = o.id;
      step = c.point_step;
      x_offset = field_offset(c, "x", sensor_msgs_msg_dds__PointField__FLOAT32);
      z_offset = field_offset(c, "z", sensor_msgs_msg_dds__PointField__FLOAT32);
      label_offset = field_offset(c, "label", sensor_msgs_msg_dds__PointField__UINT32);
      measured_offset = field_offset(c, "measured", sensor_msgs_msg_dds__PointField__UINT8);
      measured = inferred = bad_flag = 0;
      for (std::uint32_t i = 0; z_offset >= 0 && i < c.width; ++i) {
        float v;
        std::memcpy(&v, c.data._buffer + i * c.point_step + z_offset, 4);
        finite = finite && std::isfinite(v);
        if (measured_offset < 0) continue;
        const std::uint8_t f = c.data._buffer[i * c.point_step + measured_offset];
        measured += f == 1;
        inferred += f == 0;
        bad_flag += f > 1;
      }
    });
    clouds.take_each([&](const sensor_msgs_msg_dds__PointCloud2_& c, const dds_sample_info_t&) {
      ++cloud_samples;
      cloud_width = c.width;
    });
    objs.take_each([&](const echosight_msg_dds__DetectedObjects_& o, const dds_sample_info_t&) {
      if (o.objects._length) detected_label = o.objects._buffer[0].label;
    });
  };
  drain_until_done(pipeline, drain, [&] { return samples != 0; });
  const seg::SegmentationWorker& wk = so.worker();
  std::printf(
      "[ completion ] cycles %llu, published %llu, object points %llu, completions %llu, "
      "skipped %llu, budget misses %llu, last completion %.1f ms\n",
      static_cast<unsigned long long>(wk.cycles()), static_cast<unsigned long long>(wk.published()),
      static_cast<unsigned long long>(wk.object_points()),
      static_cast<unsigned long long>(wk.completions()),
      static_cast<unsigned long long>(wk.completions_skipped()),
      static_cast<unsigned long long>(wk.completion_budget_misses()), wk.completion_s() * 1e3);
  EXPECT_GE(so.worker().completions(), 1u);
  EXPECT_EQ(out.publisher().completions_published(), so.worker().completions());
  EXPECT_EQ(out.publisher().write_errors(), 0u);
  ASSERT_GT(samples, 0u) << "no completed object received";
  EXPECT_EQ(x_offset, 0);
  EXPECT_EQ(z_offset, 8);
  // Issue #23: each point's part label and whether it was measured or inferred.
  EXPECT_EQ(step, kCompletedPointStep);
  EXPECT_EQ(label_offset, 12);
  EXPECT_EQ(measured_offset, 16);
  EXPECT_GT(measured, 0u) << "keep_input / the symmetry fusion keep measured points";
  EXPECT_GT(inferred, 0u);
  EXPECT_EQ(bad_flag, 0u);
  EXPECT_EQ(width, so.worker().completed_points());
  // The same cloud alone on rt/echosight/completed_object, for ROS 2 tools.
  EXPECT_EQ(cloud_samples, samples);
  EXPECT_EQ(cloud_width, width);
  EXPECT_TRUE(finite);
  EXPECT_EQ(id, 1u);
  EXPECT_EQ(label, detected_label);
}
