#pragma once
// Samples for the headset tests: PointCloud2 / DetectedObjects_ / CompletedObjects_ C structs
// that point into storage the helper owns, built from the layouts of pipeline/dds/point_layout.h
// (what the daemon publishes). A test may then break any field to make a malformed sample.
#include <cstdint>
#include <cstring>
#include <memory>
#include <vector>

#include "echosight.h"
#include "pipeline/dds/point_layout.h"
#include "ros2_types.h"

namespace echosight::test {

struct OwnedCloud {
  std::vector<sensor_msgs_msg_dds__PointField_> fields;
  std::vector<std::uint8_t> data;
  sensor_msgs_msg_dds__PointCloud2_ msg{};
  // Points msg's sequences at the vectors (after any change to them).
  sensor_msgs_msg_dds__PointCloud2_& sync() {
    static char frame_id[] = "base";
    msg.header.frame_id = frame_id;
    msg.fields._buffer = fields.data();
    msg.fields._length = msg.fields._maximum = static_cast<std::uint32_t>(fields.size());
    msg.data._buffer = data.data();
    msg.data._length = msg.data._maximum = static_cast<std::uint32_t>(data.size());
    return msg;
  }
};

// A dense cloud of n points of `step` bytes in the layout `specs`, height 1.
template <std::size_t N, typename P>
std::unique_ptr<OwnedCloud> make_cloud(const dds::FieldSpec (&specs)[N], std::uint32_t step,
                                       const std::vector<P>& points) {
  static_assert(std::is_trivially_copyable_v<P>);
  auto c = std::make_unique<OwnedCloud>();
  sensor_msgs_msg_dds__PointField_ f[N];
  dds::fill_fields(specs, f);
  c->fields.assign(f, f + N);
  c->data.resize(points.size() * sizeof(P));
  if (!points.empty()) std::memcpy(c->data.data(), points.data(), c->data.size());
  c->msg.height = 1;
  c->msg.width = static_cast<std::uint32_t>(points.size());
  c->msg.point_step = step;
  c->msg.row_step = static_cast<std::uint32_t>(step * points.size());
  c->msg.is_dense = true;
  c->sync();
  return c;
}

inline std::unique_ptr<OwnedCloud> scene_cloud(const std::vector<dds::ScenePoint>& p) {
  return make_cloud(dds::kScenePointFields, dds::kScenePointStep, p);
}
inline std::unique_ptr<OwnedCloud> label_cloud(const std::vector<dds::LabelPoint>& p) {
  return make_cloud(dds::kLabelPointFields, dds::kLabelPointStep, p);
}
inline std::unique_ptr<OwnedCloud> completed_cloud(const std::vector<dds::CompletedPoint>& p) {
  return make_cloud(dds::kCompletedPointFields, dds::kCompletedPointStep, p);
}

// One CompletedObjects_ sample holding the given objects' clouds.
struct OwnedCompleted {
  std::vector<std::unique_ptr<OwnedCloud>> clouds;
  std::vector<echosight_msg_dds__CompletedObject_> objects;
  echosight_msg_dds__CompletedObjects_ msg{};
  echosight_msg_dds__CompletedObjects_& sync() {
    static char frame_id[] = "base";
    msg.header.frame_id = frame_id;
    for (std::size_t i = 0; i < objects.size(); ++i) objects[i].points = clouds[i]->sync();
    msg.objects._buffer = objects.data();
    msg.objects._length = msg.objects._maximum = static_cast<std::uint32_t>(objects.size());
    return msg;
  }
  void add(std::uint32_t id, std::uint32_t label, std::unique_ptr<OwnedCloud> cloud) {
    echosight_msg_dds__CompletedObject_ o{};
    o.id = id;
    o.label = label;
    objects.push_back(o);
    clouds.push_back(std::move(cloud));
    sync();
  }
};

struct OwnedDetected {
  std::vector<echosight_msg_dds__DetectedObject_> objects;
  echosight_msg_dds__DetectedObjects_ msg{};
  echosight_msg_dds__DetectedObjects_& sync() {
    static char frame_id[] = "base";
    msg.header.frame_id = frame_id;
    msg.objects._buffer = objects.data();
    msg.objects._length = msg.objects._maximum = static_cast<std::uint32_t>(objects.size());
    return msg;
  }
  void add(std::uint32_t id, std::uint32_t label, float score, double cx, double cy, double cz,
           double ex, double ey, double ez) {
    echosight_msg_dds__DetectedObject_ o{};
    o.id = id;
    o.label = label;
    o.score = score;
    o.centroid.x = cx, o.centroid.y = cy, o.centroid.z = cz;
    o.extent.x = ex, o.extent.y = ey, o.extent.z = ez;
    objects.push_back(o);
    sync();
  }
};

// n x n points on a square grid of `pitch` metres centred at (cx, cy), height z.
template <typename F>
void grid(double cx, double cy, double z, int n, double pitch, F&& emit) {
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j)
      emit(static_cast<float>(cx + (i - (n - 1) / 2.0) * pitch),
           static_cast<float>(cy + (j - (n - 1) / 2.0) * pitch), static_cast<float>(z));
}

}  // namespace echosight::test
