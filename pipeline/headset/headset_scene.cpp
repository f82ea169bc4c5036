#include "pipeline/headset/headset_scene.h"

#include <cmath>
#include <cstring>
#include <fstream>
#include <stdexcept>

#include "pipeline/dds/wall_clock.h"
#include "pipeline/headset/cloud_layout.h"

namespace echosight::headset {

bool HeadsetScene::on_scene(const sensor_msgs_msg_dds__PointCloud2_& c) {
  CloudLayout l;
  if (!read_layout(c, &l)) {
    ++malformed_scenes_;
    return false;
  }
  scene_.resize(l.points);
  for (std::size_t i = 0; i < l.points; ++i)
    scene_[i] = {cloud_f32(c, i, l.x),
                 cloud_f32(c, i, l.y),
                 cloud_f32(c, i, l.z),
                 l.intensity >= 0 ? cloud_f32(c, i, l.intensity) : 0.f,
                 l.count >= 0 ? cloud_u32(c, i, l.count) : 1u,
                 l.label >= 0 ? cloud_u32(c, i, l.label) : 0u,
                 l.confidence >= 0 ? cloud_f32(c, i, l.confidence) : 1.f};
  scene_stamp_ = dds::from_ros_time(c.header.stamp);
  // Frames captured before the snapshot are in it now.
  std::erase_if(since_scene_, [this](const Frame& f) { return f.stamp <= scene_stamp_; });
  ++scenes_;
  return true;
}

bool HeadsetScene::on_frame(const sensor_msgs_msg_dds__PointCloud2_& c) {
  CloudLayout l;
  if (!read_layout(c, &l)) {
    ++malformed_frames_;
    return false;
  }
  const TimeNs stamp = dds::from_ros_time(c.header.stamp);
  if (frames_ > 0 && stamp <= last_stamp_) ++out_of_order_;
  if (frames_ == 0) first_stamp_ = stamp;
  last_stamp_ = stamp;
  ++frames_;
  frame_points_ += l.points;
  if (stamp <= scene_stamp_) return true;
  Frame f{stamp, std::vector<PointXYZI>(l.points)};
  for (std::size_t i = 0; i < l.points; ++i)
    f.pts[i] = {cloud_f32(c, i, l.x), cloud_f32(c, i, l.y), cloud_f32(c, i, l.z),
                l.intensity >= 0 ? cloud_f32(c, i, l.intensity) : 0.f,
                l.confidence >= 0 ? cloud_f32(c, i, l.confidence) : 1.f};
  since_scene_.push_back(std::move(f));
  return true;
}

bool HeadsetScene::on_segmentation(const sensor_msgs_msg_dds__PointCloud2_& c) {
  CloudLayout l;
  if (!read_layout(c, &l)) {
    ++malformed_segmentations_;
    return false;
  }
  segmentation_.resize(l.points);
  for (std::size_t i = 0; i < l.points; ++i)
    segmentation_[i] = {cloud_f32(c, i, l.x), cloud_f32(c, i, l.y), cloud_f32(c, i, l.z),
                        l.label >= 0 ? cloud_u32(c, i, l.label) : 0u};
  ++segmentations_;
  return true;
}

bool HeadsetScene::on_detected(const echosight_msg_dds__DetectedObjects_& d) {
  if (d.objects._length > 0 && d.objects._buffer == nullptr) {
    ++malformed_detections_;
    return false;
  }
  std::vector<ObjectBox> boxes;
  boxes.reserve(d.objects._length);
  for (std::uint32_t i = 0; i < d.objects._length; ++i) {
    const echosight_msg_dds__DetectedObject_& o = d.objects._buffer[i];
    const double v[6] = {o.centroid.x, o.centroid.y, o.centroid.z,
                         o.extent.x,   o.extent.y,   o.extent.z};
    bool ok = std::isfinite(o.score);
    for (int k = 0; k < 6; ++k) ok = ok && std::isfinite(v[k]) && std::abs(v[k]) < 1e6;
    for (int k = 3; k < 6; ++k) ok = ok && v[k] >= 0;
    if (!ok) {
      ++malformed_detections_;
      return false;
    }
    ObjectBox b;
    b.id = o.id;
    b.label = o.label;
    b.score = o.score;
    b.centre = Eigen::Vector3f(static_cast<float>(v[0]), static_cast<float>(v[1]),
                               static_cast<float>(v[2]));
    b.extent = Eigen::Vector3f(static_cast<float>(v[3]), static_cast<float>(v[4]),
                               static_cast<float>(v[5]));
    boxes.push_back(b);
  }
  objects_ = std::move(boxes);
  ++detections_;
  return true;
}

bool HeadsetScene::on_completed(const echosight_msg_dds__CompletedObjects_& c) {
  if (c.objects._length > 0 && c.objects._buffer == nullptr) {
    ++malformed_completions_;
    return false;
  }
  std::vector<CompletedViewPoint> pts;
  for (std::uint32_t k = 0; k < c.objects._length; ++k) {
    const echosight_msg_dds__CompletedObject_& o = c.objects._buffer[k];
    CloudLayout l;
    if (!read_layout(o.points, &l)) {
      ++malformed_completions_;
      return false;
    }
    for (std::size_t i = 0; i < l.points; ++i)
      pts.push_back({cloud_f32(o.points, i, l.x), cloud_f32(o.points, i, l.y),
                     cloud_f32(o.points, i, l.z),
                     // Without a per-point label the object's own label stands for its parts.
                     l.label >= 0 ? cloud_u32(o.points, i, l.label) : o.label,
                     // Without the flag nothing says a point was measured: inferred.
                     l.measured >= 0 && cloud_u8(o.points, i, l.measured) != 0, o.id});
  }
  completed_ = std::move(pts);
  completed_objects_ = c.objects._length;
  ++completions_;
  return true;
}

std::size_t HeadsetScene::completed_inferred() const {
  std::size_t n = 0;
  for (const auto& p : completed_) n += p.measured ? 0 : 1;
  return n;
}

std::vector<ViewPoint> HeadsetScene::scene_points() const {
  std::vector<ViewPoint> v;
  v.reserve(scene_.size());
  for (const auto& p : scene_) v.push_back({p.x, p.y, p.z, p.intensity, p.label});
  return v;
}

std::vector<ViewPoint> HeadsetScene::frame_points_since_scene() const {
  std::vector<ViewPoint> v;
  for (const auto& f : since_scene_)
    for (const auto& p : f.pts) v.push_back({p.x, p.y, p.z, p.intensity, 0});
  return v;
}

std::vector<ViewPoint> HeadsetScene::points() const {
  std::vector<ViewPoint> v = scene_points();
  const std::vector<ViewPoint> f = frame_points_since_scene();
  v.insert(v.end(), f.begin(), f.end());
  return v;
}

std::vector<ViewPoint> HeadsetScene::segmentation_points() const {
  std::vector<ViewPoint> v;
  v.reserve(segmentation_.size());
  for (const auto& p : segmentation_) v.push_back({p.x, p.y, p.z, 0.f, p.label});
  return v;
}

Eigen::Vector3d HeadsetScene::centre() const {
  Eigen::Vector3d c = Eigen::Vector3d::Zero();
  std::size_t n = 0;
  auto add = [&](float x, float y, float z) { c += Eigen::Vector3d(x, y, z), ++n; };
  for (const auto& p : scene_) add(p.x, p.y, p.z);
  if (n == 0)
    for (const auto& p : segmentation_) add(p.x, p.y, p.z);
  if (n == 0)
    for (const auto& p : completed_) add(p.x, p.y, p.z);
  return n ? Eigen::Vector3d(c / static_cast<double>(n)) : c;
}

void HeadsetScene::write_ply(const std::string& path) const {
  std::ofstream f(path, std::ios::binary);
  f << "ply\nformat binary_little_endian 1.0\ncomment echosight-headset scene "
       "(rt/echosight/scene), metres, base "
       "frame\nelement vertex "
    << scene_.size()
    << "\nproperty float x\nproperty float y\nproperty float z\nproperty float intensity\nproperty "
       "uint "
       "count\nproperty uint label\nproperty float confidence\nend_header\n";
  f.write(reinterpret_cast<const char*>(scene_.data()),
          static_cast<std::streamsize>(scene_.size() * sizeof(dds::ScenePoint)));
  if (!f) throw std::runtime_error(path + ": write failed");
}

void HeadsetScene::write_completed_ply(const std::string& path) const {
  std::ofstream f(path, std::ios::binary);
  f << "ply\nformat binary_little_endian 1.0\ncomment echosight-headset completed objects "
       "(rt/echosight/completed_objects), metres, base frame; measured 1 = measured, 0 = "
       "inferred\nelement vertex "
    << completed_.size()
    << "\nproperty float x\nproperty float y\nproperty float z\nproperty uint label\nproperty "
       "uchar measured\nend_header\n";
  // Packed, 17 bytes a vertex as the header says (the layout of echosightd's
  // object_completed.ply, so one reader takes both).
  for (const auto& p : completed_) {
    char b[17];
    const std::uint8_t m = p.measured ? 1 : 0;
    std::memcpy(b, &p.x, 4);
    std::memcpy(b + 4, &p.y, 4);
    std::memcpy(b + 8, &p.z, 4);
    std::memcpy(b + 12, &p.label, 4);
    std::memcpy(b + 16, &m, 1);
    f.write(b, sizeof b);
  }
  if (!f) throw std::runtime_error(path + ": write failed");
}

}  // namespace echosight::headset
