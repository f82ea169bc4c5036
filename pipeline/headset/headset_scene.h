#pragma once
// HeadsetScene: what the glasses know: the newest scene snapshot (rt/echosight/scene), the
// per-frame points received since that snapshot was taken (so the view is current between
// snapshots), and the newest probe pose. Also checks the per-frame stream: stamps (capture
// times) must strictly increase; a batch whose stamp does not is counted as out of order.
#include <Eigen/Geometry>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "pipeline/dds/point_layout.h"
#include "pipeline/messages/point_batch_msg.h"
#include "pipeline/runtime/clock.h"

namespace echosight::headset {

struct ViewPoint {
  float x, y, z, intensity;
  std::uint32_t label;
};

class HeadsetScene {
 public:
  void on_scene(const sensor_msgs_msg_dds__PointCloud2_& c);
  void on_frame(const sensor_msgs_msg_dds__PointCloud2_& c);
  void on_probe_pose(const Eigen::Isometry3d& probe_to_base) { probe_to_base_ = probe_to_base; }

  // Scene points followed by the newer frame points.
  std::vector<ViewPoint> points() const;
  const std::optional<Eigen::Isometry3d>& probe_to_base() const { return probe_to_base_; }
  std::size_t scene_size() const { return scene_.size(); }
  std::uint64_t frames() const { return frames_; }
  std::uint64_t frame_points() const { return frame_points_; }
  std::uint64_t out_of_order() const { return out_of_order_; }
  std::uint64_t scenes() const { return scenes_; }
  std::uint64_t malformed() const { return malformed_; }
  TimeNs first_frame_stamp() const { return first_stamp_; }
  TimeNs last_frame_stamp() const { return last_stamp_; }
  // scene.ply: binary little-endian, float x y z intensity, uint count label, float confidence
  // (the scene layout).
  void write_ply(const std::string& path) const;

 private:
  std::vector<dds::ScenePoint> scene_;
  TimeNs scene_stamp_ = 0;
  struct Frame {
    TimeNs stamp;
    std::vector<PointXYZI> pts;
  };
  std::vector<Frame> since_scene_;
  std::optional<Eigen::Isometry3d> probe_to_base_;
  std::uint64_t frames_ = 0, frame_points_ = 0, out_of_order_ = 0, scenes_ = 0, malformed_ = 0;
  TimeNs first_stamp_ = 0, last_stamp_ = 0;
};

}  // namespace echosight::headset
