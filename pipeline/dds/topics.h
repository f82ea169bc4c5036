#pragma once
// The DDS topics echosight publishes: names (ROS 2 form: rt/<ros topic>), types, and the QoS
// of each, in one place so the daemon, the headset and the tests agree. Why each QoS: docs/dds.md.
#include "echosight.h"
#include "pipeline/dds/dds_entity.h"
#include "ros2_types.h"

namespace echosight::dds {

// ROS 2 topic /echosight/frame_points etc.
inline constexpr const char* kFramePointsTopic = "rt/echosight/frame_points";  // PointCloud2
inline constexpr const char* kSceneTopic = "rt/echosight/scene";               // PointCloud2
inline constexpr const char* kProbePoseTopic = "rt/echosight/probe_pose";      // PoseStamped
inline constexpr const char* kViewerPoseTopic = "rt/echosight/viewer_pose";    // PoseStamped
inline constexpr const char* kStatusTopic = "rt/echosight/status";             // PipelineStatus
inline constexpr const char* kDetectedObjectsTopic = "rt/echosight/detected_objects";
inline constexpr const char* kCompletedObjectsTopic = "rt/echosight/completed_objects";
// The newest completed object alone as a PointCloud2 (x y z label measured), for ROS 2 tools
// (RViz2, ros2 topic echo) that do not know CompletedObjects_.
inline constexpr const char* kCompletedObjectTopic = "rt/echosight/completed_object";
// The segmentation worker's labelled region (PointCloud2, x y z label): issue #6.
inline constexpr const char* kSegmentationTopic = "rt/echosight/segmentation";

// Per-frame stage stamps (FrameTrace_), with dds.frame_trace = true: latency by stage.
inline constexpr const char* kFrameTraceTopic = "rt/echosight/frame_trace";

inline constexpr const char* kBaseFrameId = "base";  // header.frame_id of everything we publish

// Per-frame points: every batch to every reader that keeps up; depth bounds what a slow
// reader may lag before the oldest batches are overwritten (the daemon never blocks on it).
inline Qos frame_points_qos(int depth) {
  Qos q;
  q.reliable().keep_last(depth).volatile_durability().xcdr1();
  return q;
}
// The scene: only the newest matters; transient-local so a late joiner gets it on match.
inline Qos scene_qos() {
  Qos q;
  q.reliable(DDS_SECS(1)).keep_last(1).transient_local().xcdr1();
  return q;
}
// Poses: the newest matters, also for late joiners.
inline Qos pose_qos() {
  Qos q;
  q.reliable().keep_last(1).transient_local().xcdr1();
  return q;
}
// Status at 1 Hz: the newest for late joiners; a short history for plotting tools.
inline Qos status_qos() {
  Qos q;
  q.reliable().keep_last(1).transient_local().xcdr1();
  return q;
}
// Segmentation / completion results: like the scene (the newest matters, late joiners get it).
inline Qos results_qos() { return scene_qos(); }

}  // namespace echosight::dds
