#include "pipeline/headset/headset_scene.h"

#include <cstring>
#include <fstream>
#include <stdexcept>

#include "pipeline/dds/wall_clock.h"

namespace echosight::headset {

namespace {

float read_f32(const std::uint8_t* p) {
  float v;
  std::memcpy(&v, p, 4);
  return v;
}
std::uint32_t read_u32(const std::uint8_t* p) {
  std::uint32_t v;
  std::memcpy(&v, p, 4);
  return v;
}

// Offsets of x y z (required) and intensity, count, label, confidence (optional) in a cloud,
// or false.
struct Layout {
  int x, y, z, intensity, count, label, confidence;
};
bool layout_of(const sensor_msgs_msg_dds__PointCloud2_& c, Layout* l) {
  using dds::field_offset;
  constexpr std::uint8_t f32 = sensor_msgs_msg_dds__PointField__FLOAT32;
  constexpr std::uint8_t u32 = sensor_msgs_msg_dds__PointField__UINT32;
  *l = {field_offset(c, "x", f32),         field_offset(c, "y", f32),
        field_offset(c, "z", f32),         field_offset(c, "intensity", f32),
        field_offset(c, "count", u32),     field_offset(c, "label", u32),
        field_offset(c, "confidence", f32)};
  if (l->x < 0 || l->y < 0 || l->z < 0 || c.is_bigendian || c.point_step == 0) return false;
  for (int o : {l->x, l->y, l->z, l->intensity, l->count, l->label, l->confidence})
    if (o >= 0 && static_cast<std::uint32_t>(o) + 4 > c.point_step) return false;
  // width x height x point_step can pass 2^64 (a sample may claim anything): compare the point
  // count against what the data holds instead.
  const std::uint64_t points = static_cast<std::uint64_t>(c.width) * c.height;
  return points <= c.data._length / c.point_step;
}

}  // namespace

void HeadsetScene::on_scene(const sensor_msgs_msg_dds__PointCloud2_& c) {
  Layout l;
  if (!layout_of(c, &l)) {
    ++malformed_;
    return;
  }
  const std::size_t n = static_cast<std::size_t>(c.width) * c.height;
  scene_.resize(n);
  for (std::size_t i = 0; i < n; ++i) {
    const std::uint8_t* p = c.data._buffer + i * c.point_step;
    scene_[i] = {read_f32(p + l.x),
                 read_f32(p + l.y),
                 read_f32(p + l.z),
                 l.intensity >= 0 ? read_f32(p + l.intensity) : 0.f,
                 l.count >= 0 ? read_u32(p + l.count) : 1u,
                 l.label >= 0 ? read_u32(p + l.label) : 0u,
                 l.confidence >= 0 ? read_f32(p + l.confidence) : 1.f};
  }
  scene_stamp_ = dds::from_ros_time(c.header.stamp);
  // Frames captured before the snapshot are in it now.
  std::erase_if(since_scene_, [this](const Frame& f) { return f.stamp <= scene_stamp_; });
  ++scenes_;
}

void HeadsetScene::on_frame(const sensor_msgs_msg_dds__PointCloud2_& c) {
  Layout l;
  if (!layout_of(c, &l)) {
    ++malformed_;
    return;
  }
  const TimeNs stamp = dds::from_ros_time(c.header.stamp);
  if (frames_ > 0 && stamp <= last_stamp_) ++out_of_order_;
  if (frames_ == 0) first_stamp_ = stamp;
  last_stamp_ = stamp;
  ++frames_;
  const std::size_t n = static_cast<std::size_t>(c.width) * c.height;
  frame_points_ += n;
  if (stamp <= scene_stamp_) return;
  Frame f{stamp, std::vector<PointXYZI>(n)};
  for (std::size_t i = 0; i < n; ++i) {
    const std::uint8_t* p = c.data._buffer + i * c.point_step;
    f.pts[i] = {read_f32(p + l.x), read_f32(p + l.y), read_f32(p + l.z),
                l.intensity >= 0 ? read_f32(p + l.intensity) : 0.f,
                l.confidence >= 0 ? read_f32(p + l.confidence) : 1.f};
  }
  since_scene_.push_back(std::move(f));
}

std::vector<ViewPoint> HeadsetScene::points() const {
  std::vector<ViewPoint> v;
  v.reserve(scene_.size());
  for (const auto& p : scene_) v.push_back({p.x, p.y, p.z, p.intensity, p.label});
  for (const auto& f : since_scene_)
    for (const auto& p : f.pts) v.push_back({p.x, p.y, p.z, p.intensity, 0});
  return v;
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

}  // namespace echosight::headset
