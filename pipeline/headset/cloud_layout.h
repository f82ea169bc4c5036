#pragma once
// The checks every PointCloud2 the headset takes goes through (scene, frame points,
// segmentation, the completed objects' clouds). Any participant on the domain may publish on
// our topics, so a cloud is outside input: it is accepted only when its fields and size agree
// with its data, and every point's numbers are finite (the daemon publishes dense clouds;
// a NaN coordinate or intensity would reach the renderer's float -> int conversions).
// Like RViz, any layout with float32 x y z is taken; the other fields are optional.
#include <cstdint>
#include <cstring>

#include "ros2_types.h"

namespace echosight::headset {

// Byte offsets of the fields in a point, -1 where absent, and the point count.
struct CloudLayout {
  int x = -1, y = -1, z = -1;
  int intensity = -1, confidence = -1;  // float32
  int count = -1, label = -1;           // uint32
  int measured = -1;                    // uint8
  std::size_t points = 0;
};

// c's layout, or false (malformed) when: float32 x, y or z is missing; the cloud is big-endian;
// point_step is 0 or a field does not fit in it; the data is not exactly width x height x
// point_step bytes (computed without overflow: a sample may claim 2^32 x 2^32 points); or a
// point's x, y, z, intensity or confidence is not finite.
bool read_layout(const sensor_msgs_msg_dds__PointCloud2_& c, CloudLayout* l);

// Field `offset` of point i of a cloud read_layout accepted (unaligned reads).
inline float cloud_f32(const sensor_msgs_msg_dds__PointCloud2_& c, std::size_t i, int offset) {
  float v;
  std::memcpy(&v, c.data._buffer + i * c.point_step + offset, 4);
  return v;
}
inline std::uint32_t cloud_u32(const sensor_msgs_msg_dds__PointCloud2_& c, std::size_t i,
                               int offset) {
  std::uint32_t v;
  std::memcpy(&v, c.data._buffer + i * c.point_step + offset, 4);
  return v;
}
inline std::uint8_t cloud_u8(const sensor_msgs_msg_dds__PointCloud2_& c, std::size_t i,
                             int offset) {
  return c.data._buffer[i * c.point_step + offset];
}

}  // namespace echosight::headset
