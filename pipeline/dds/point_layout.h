#pragma once
// The point layouts of our PointCloud2 topics (little-endian, height 1, dense):
//   frame points (rt/echosight/frame_points): x y z intensity confidence, float32 each, 20
//     bytes; the layout of PointXYZI, so a batch is published straight from its ring slot.
//     confidence: the occupancy probability of the point's voxel once the point is in the map.
//   scene (rt/echosight/scene): x y z intensity (float32) count label (uint32) confidence
//     (float32), 28 bytes: one point per output voxel of the evidence map at the mean of its
//     points; intensity is the voxel's mean, label the part label the newest segmentation gave
//     the voxel (inference/seg_classes.h; 0 none, also for a voxel no segmentation has seen
//     yet), confidence its occupancy probability (>= the map's threshold).
#include <cstdint>

#include "pipeline/messages/point_batch_msg.h"
#include "ros2_types.h"

namespace echosight::dds {

struct ScenePoint {
  float x, y, z, intensity;
  std::uint32_t count, label;
  float confidence;
};
static_assert(sizeof(ScenePoint) == 28);

struct FieldSpec {
  const char* name;
  std::uint32_t offset;
  std::uint8_t datatype;
};
inline constexpr FieldSpec kFramePointFields[] = {
    {"x", 0, sensor_msgs_msg_dds__PointField__FLOAT32},
    {"y", 4, sensor_msgs_msg_dds__PointField__FLOAT32},
    {"z", 8, sensor_msgs_msg_dds__PointField__FLOAT32},
    {"intensity", 12, sensor_msgs_msg_dds__PointField__FLOAT32},
    {"confidence", 16, sensor_msgs_msg_dds__PointField__FLOAT32}};
inline constexpr std::uint32_t kFramePointStep = 20;
static_assert(sizeof(PointXYZI) == kFramePointStep, "frame points are published from the ring");
inline constexpr FieldSpec kScenePointFields[] = {
    {"x", 0, sensor_msgs_msg_dds__PointField__FLOAT32},
    {"y", 4, sensor_msgs_msg_dds__PointField__FLOAT32},
    {"z", 8, sensor_msgs_msg_dds__PointField__FLOAT32},
    {"intensity", 12, sensor_msgs_msg_dds__PointField__FLOAT32},
    {"count", 16, sensor_msgs_msg_dds__PointField__UINT32},
    {"label", 20, sensor_msgs_msg_dds__PointField__UINT32},
    {"confidence", 24, sensor_msgs_msg_dds__PointField__FLOAT32}};
inline constexpr std::uint32_t kScenePointStep = 28;
// Segmentation (rt/echosight/segmentation): x y z (float32) label (uint32), 16 bytes; one point
// per voxel of the region of interest, label as inference/seg_classes.h (0 none).
struct LabelPoint {
  float x, y, z;
  std::uint32_t label;
};
static_assert(sizeof(LabelPoint) == 16);
inline constexpr FieldSpec kLabelPointFields[] = {
    {"x", 0, sensor_msgs_msg_dds__PointField__FLOAT32},
    {"y", 4, sensor_msgs_msg_dds__PointField__FLOAT32},
    {"z", 8, sensor_msgs_msg_dds__PointField__FLOAT32},
    {"label", 12, sensor_msgs_msg_dds__PointField__UINT32}};
inline constexpr std::uint32_t kLabelPointStep = 16;
// A completed object (rt/echosight/completed_objects, CompletedObject_.points, and the same cloud
// alone on rt/echosight/completed_object for ROS 2 tools): x y z (float32), label (uint32: the
// part label of the nearest measured point of the object, inference/seg_classes.h), measured
// (uint8: 1 = a measured point of the cut-out object, 0 = inferred by the completion), 3 bytes
// of padding; 20 bytes.
struct CompletedPoint {
  float x, y, z;
  std::uint32_t label;
  std::uint8_t measured;
  std::uint8_t pad[3];
};
static_assert(sizeof(CompletedPoint) == 20);
inline constexpr FieldSpec kCompletedPointFields[] = {
    {"x", 0, sensor_msgs_msg_dds__PointField__FLOAT32},
    {"y", 4, sensor_msgs_msg_dds__PointField__FLOAT32},
    {"z", 8, sensor_msgs_msg_dds__PointField__FLOAT32},
    {"label", 12, sensor_msgs_msg_dds__PointField__UINT32},
    {"measured", 16, sensor_msgs_msg_dds__PointField__UINT8}};
inline constexpr std::uint32_t kCompletedPointStep = 20;

// Fills dst[] from specs; the names point at the static strings (no allocation). dst is an
// array of the spec table's size, so a field added to a layout cannot overrun it.
template <std::size_t N>
void fill_fields(const FieldSpec (&specs)[N], sensor_msgs_msg_dds__PointField_ (&dst)[N]) noexcept {
  for (std::size_t i = 0; i < N; ++i) {
    dst[i].name = const_cast<char*>(specs[i].name);
    dst[i].offset = specs[i].offset;
    dst[i].datatype = specs[i].datatype;
    dst[i].count = 1;
  }
}

// Offset of a named field in a received cloud, or -1 (the headset accepts any layout that has
// x y z and optionally intensity / label, as RViz does).
inline int field_offset(const sensor_msgs_msg_dds__PointCloud2_& c, const char* name,
                        std::uint8_t datatype) noexcept {
  for (std::uint32_t i = 0; i < c.fields._length; ++i) {
    const auto& f = c.fields._buffer[i];
    const char* a = f.name;
    const char* b = name;
    while (*a && *a == *b) ++a, ++b;
    if (*a == 0 && *b == 0 && f.datatype == datatype) return static_cast<int>(f.offset);
  }
  return -1;
}

}  // namespace echosight::dds
