#pragma once
// HeadsetScene: what the glasses know: the newest scene snapshot (rt/echosight/scene), the
// per-frame points received since that snapshot was taken (so the view is current between
// snapshots), the newest probe pose, and the newest inference results: the labelled region
// (rt/echosight/segmentation), the object of interest (rt/echosight/detected_objects) and its
// completion (rt/echosight/completed_objects). Also checks the per-frame stream: stamps
// (capture times) must strictly increase; a batch whose stamp does not is counted as out of
// order.
//
// Every sample is outside input: one that fails the checks (cloud_layout.h; for detected
// objects a non-finite or negative box) is counted as malformed on its topic and skipped, and
// what was kept before stays. Labels are kept as received: one outside the known classes is
// drawn as unknown (label_palette.h), never indexed with.
#include <Eigen/Geometry>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "echosight.h"
#include "pipeline/dds/point_layout.h"
#include "pipeline/messages/point_batch_msg.h"
#include "pipeline/runtime/clock.h"

namespace echosight::headset {

struct ViewPoint {
  float x, y, z, intensity;
  std::uint32_t label;
};

// One object of interest: an axis-aligned box (base frame, metres).
struct ObjectBox {
  std::uint32_t id = 0, label = 0;
  float score = 0;
  Eigen::Vector3f centre = Eigen::Vector3f::Zero(), extent = Eigen::Vector3f::Zero();
};

// One point of a completed object.
struct CompletedViewPoint {
  float x, y, z;
  std::uint32_t label;   // part label
  bool measured;         // false: inferred by the completion network
  std::uint32_t object;  // CompletedObject_.id
};

class HeadsetScene {
 public:
  // Each returns whether the sample was taken (false: malformed, counted, skipped).
  bool on_scene(const sensor_msgs_msg_dds__PointCloud2_& c);
  bool on_frame(const sensor_msgs_msg_dds__PointCloud2_& c);
  bool on_segmentation(const sensor_msgs_msg_dds__PointCloud2_& c);
  bool on_detected(const echosight_msg_dds__DetectedObjects_& d);
  bool on_completed(const echosight_msg_dds__CompletedObjects_& c);
  void on_probe_pose(const Eigen::Isometry3d& probe_to_base) { probe_to_base_ = probe_to_base; }

  // Scene points followed by the newer frame points (frame points carry label 0).
  std::vector<ViewPoint> points() const;
  std::vector<ViewPoint> scene_points() const;
  std::vector<ViewPoint> frame_points_since_scene() const;
  // The newest segmentation's points (intensity 0).
  std::vector<ViewPoint> segmentation_points() const;
  const std::vector<ObjectBox>& objects() const { return objects_; }
  const std::vector<CompletedViewPoint>& completed() const { return completed_; }
  const std::optional<Eigen::Isometry3d>& probe_to_base() const { return probe_to_base_; }

  std::size_t scene_size() const { return scene_.size(); }
  std::uint64_t frames() const { return frames_; }
  std::uint64_t frame_points() const { return frame_points_; }
  std::uint64_t out_of_order() const { return out_of_order_; }
  std::uint64_t scenes() const { return scenes_; }
  std::uint64_t segmentations() const { return segmentations_; }
  std::uint64_t detections() const { return detections_; }
  std::uint64_t completions() const { return completions_; }
  std::size_t segmentation_size() const { return segmentation_.size(); }
  std::size_t completed_inferred() const;
  std::size_t completed_objects() const { return completed_objects_; }
  // Malformed samples per topic, and all together.
  std::uint64_t malformed_frames() const { return malformed_frames_; }
  std::uint64_t malformed_scenes() const { return malformed_scenes_; }
  std::uint64_t malformed_segmentations() const { return malformed_segmentations_; }
  std::uint64_t malformed_detections() const { return malformed_detections_; }
  std::uint64_t malformed_completions() const { return malformed_completions_; }
  std::uint64_t malformed() const {
    return malformed_frames_ + malformed_scenes_ + malformed_segmentations_ +
           malformed_detections_ + malformed_completions_;
  }
  TimeNs first_frame_stamp() const { return first_stamp_; }
  TimeNs last_frame_stamp() const { return last_stamp_; }
  // Centre of the scene's points (else the segmentation's, the completed object's; else 0):
  // where the default view looks.
  Eigen::Vector3d centre() const;
  // scene.ply: binary little-endian, float x y z intensity, uint count label, float confidence
  // (the scene layout).
  void write_ply(const std::string& path) const;
  // completed.ply: the completed objects last received, binary little-endian, float x y z,
  // uint label, uchar measured (docs/file-formats.md).
  void write_completed_ply(const std::string& path) const;

 private:
  std::vector<dds::ScenePoint> scene_;
  TimeNs scene_stamp_ = 0;
  struct Frame {
    TimeNs stamp;
    std::vector<PointXYZI> pts;
  };
  std::vector<Frame> since_scene_;
  std::vector<dds::LabelPoint> segmentation_;
  std::vector<ObjectBox> objects_;
  std::vector<CompletedViewPoint> completed_;
  std::size_t completed_objects_ = 0;
  std::optional<Eigen::Isometry3d> probe_to_base_;
  std::uint64_t frames_ = 0, frame_points_ = 0, out_of_order_ = 0, scenes_ = 0, segmentations_ = 0,
                detections_ = 0, completions_ = 0;
  std::uint64_t malformed_frames_ = 0, malformed_scenes_ = 0, malformed_segmentations_ = 0,
                malformed_detections_ = 0, malformed_completions_ = 0;
  TimeNs first_stamp_ = 0, last_stamp_ = 0;
};

}  // namespace echosight::headset
