#pragma once
// A stand-in for the daemon's result topics in the headset tests: a participant publishing the
// labelled scene, the segmentation, the object of interest and the completed object with the
// QoS of pipeline/dds/topics.h (what echosightd uses), and the test scene both headset tests
// show. The test process's CYCLONEDDS_URI is the loopback profile (child_process.cpp).
#include <chrono>
#include <thread>

#include "pipeline/dds/topics.h"
#include "pipeline/dds/wall_clock.h"
#include "tests/dds/headset_test_clouds.h"

namespace echosight::test {

class ResultsPublisher {
 public:
  explicit ResultsPublisher(int domain)
      : p_(static_cast<dds_domainid_t>(domain)),
        scene_t_(p_, &sensor_msgs_msg_dds__PointCloud2__desc, dds::kSceneTopic),
        seg_t_(p_, &sensor_msgs_msg_dds__PointCloud2__desc, dds::kSegmentationTopic),
        det_t_(p_, &echosight_msg_dds__DetectedObjects__desc, dds::kDetectedObjectsTopic),
        done_t_(p_, &echosight_msg_dds__CompletedObjects__desc, dds::kCompletedObjectsTopic),
        scene(p_, scene_t_, dds::scene_qos()),
        segmentation(p_, seg_t_, dds::results_qos()),
        detected(p_, det_t_, dds::results_qos()),
        completed(p_, done_t_, dds::results_qos()) {}

  // Until every writer has a reader (the headset has matched), at most timeout_s.
  bool wait_matched(double timeout_s) const {
    const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
    while (std::chrono::steady_clock::now() < end) {
      if (scene.matched() && segmentation.matched() && detected.matched() && completed.matched())
        return true;
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    return false;
  }

 private:
  dds::Participant p_;
  dds::Topic scene_t_, seg_t_, det_t_, done_t_;

 public:
  dds::Writer<sensor_msgs_msg_dds__PointCloud2_> scene, segmentation;
  dds::Writer<echosight_msg_dds__DetectedObjects_> detected;
  dds::Writer<echosight_msg_dds__CompletedObjects_> completed;
};

// The test scene, seen from kTestViewerPose (0.5 m above the origin looking straight down; base
// (x, y) -> pixel (320 + 1108.5 x, 240 - 1108.5 y) in a 640 x 480 view with a 60 degree field
// of view), away from the legend at the top left:
//   scene patches 3 cm square (16 x 16 voxels, 2 mm pitch): body at (0.05, 0.08), wing at
//   (0.12, 0.08), tail at (0.05, 0), label 42 (unknown) at (0.12, 0), and 'none' voxels at
//   (-0.12, 0) outside the object's box;
//   segmentation: the four labelled patches;
//   detected object: a box round the labelled patches and the completed object;
//   completed object (id 1): measured engine points at (0.05, -0.08), inferred engine points at
//   (0.12, -0.08).
inline constexpr const char* kTestViewerPose = "0,0,0.5,1,0,0,0";
struct TestPatch {
  double x, y;
  std::uint32_t label;
};
inline constexpr TestPatch kTestScenePatches[] = {
    {0.05, 0.08, 1}, {0.12, 0.08, 2}, {0.05, 0.0, 3}, {0.12, 0.0, 42}};
inline constexpr TestPatch kTestMeasured{0.05, -0.08, 4}, kTestInferred{0.12, -0.08, 4};
inline constexpr int kTestPatchSide = 16;  // points
inline constexpr double kTestPitch = 0.002;
inline constexpr std::size_t kTestCompletedPoints = 2 * kTestPatchSide * kTestPatchSide;
inline constexpr std::size_t kTestInferredPoints = kTestPatchSide * kTestPatchSide;
// The pixel of base (x, y) in the test view.
inline int test_u(double x) { return static_cast<int>(320 + 1108.5 * x); }
inline int test_v(double y) { return static_cast<int>(240 - 1108.5 * y); }

struct TestSamples {
  std::unique_ptr<OwnedCloud> scene, segmentation;
  OwnedDetected detected;
  OwnedCompleted completed;
};

// The samples above, stamped capture time `stamp_ns` (wall clock).
inline TestSamples make_test_samples(TimeNs stamp_ns) {
  std::vector<dds::ScenePoint> scene;
  std::vector<dds::LabelPoint> seg;
  for (const TestPatch& p : kTestScenePatches)
    grid(p.x, p.y, 0.0, kTestPatchSide, kTestPitch, [&](float x, float y, float z) {
      scene.push_back({x, y, z, 200.f, 3u, p.label, 0.9f});
      seg.push_back({x, y, z, p.label});
    });
  grid(-0.12, 0.0, 0.0, kTestPatchSide, kTestPitch, [&](float x, float y, float z) {
    scene.push_back({x, y, z, 120.f, 3u, 0u, 0.9f});
  });
  std::vector<dds::CompletedPoint> done;
  for (const bool measured : {true, false}) {
    const TestPatch& p = measured ? kTestMeasured : kTestInferred;
    grid(p.x, p.y, 0.0, kTestPatchSide, kTestPitch, [&](float x, float y, float z) {
      done.push_back({x, y, z, p.label, static_cast<std::uint8_t>(measured ? 1 : 0), {}});
    });
  }
  TestSamples s;
  s.scene = scene_cloud(scene);
  s.segmentation = label_cloud(seg);
  s.detected.add(1, 1, 0.9f, 0.085, 0.0, 0.0, 0.11, 0.21, 0.02);
  s.completed.add(1, 1, completed_cloud(done));
  dds::set_ros_time(stamp_ns, &s.scene->msg.header.stamp);
  dds::set_ros_time(stamp_ns, &s.segmentation->msg.header.stamp);
  dds::set_ros_time(stamp_ns, &s.detected.msg.header.stamp);
  dds::set_ros_time(stamp_ns, &s.completed.msg.header.stamp);
  return s;
}

inline bool publish(const ResultsPublisher& pub, TestSamples& s) {
  return pub.scene.write(s.scene->sync()) == DDS_RETCODE_OK &&
         pub.segmentation.write(s.segmentation->sync()) == DDS_RETCODE_OK &&
         pub.detected.write(s.detected.sync()) == DDS_RETCODE_OK &&
         pub.completed.write(s.completed.sync()) == DDS_RETCODE_OK;
}

}  // namespace echosight::test
