#include "pipeline/headset/cloud_layout.h"

#include <cmath>
#include <initializer_list>

#include "pipeline/dds/point_layout.h"

namespace echosight::headset {

bool read_layout(const sensor_msgs_msg_dds__PointCloud2_& c, CloudLayout* l) {
  using dds::field_offset;
  constexpr std::uint8_t f32 = sensor_msgs_msg_dds__PointField__FLOAT32;
  constexpr std::uint8_t u32 = sensor_msgs_msg_dds__PointField__UINT32;
  constexpr std::uint8_t u8 = sensor_msgs_msg_dds__PointField__UINT8;
  *l = CloudLayout{};
  l->x = field_offset(c, "x", f32);
  l->y = field_offset(c, "y", f32);
  l->z = field_offset(c, "z", f32);
  l->intensity = field_offset(c, "intensity", f32);
  l->confidence = field_offset(c, "confidence", f32);
  l->count = field_offset(c, "count", u32);
  l->label = field_offset(c, "label", u32);
  l->measured = field_offset(c, "measured", u8);
  if (l->x < 0 || l->y < 0 || l->z < 0 || c.is_bigendian || c.point_step == 0) return false;
  if (c.data._length > 0 && c.data._buffer == nullptr) return false;
  struct Sized {
    int offset;
    std::uint32_t bytes;
  };
  for (const Sized f :
       {Sized{l->x, 4}, Sized{l->y, 4}, Sized{l->z, 4}, Sized{l->intensity, 4},
        Sized{l->confidence, 4}, Sized{l->count, 4}, Sized{l->label, 4}, Sized{l->measured, 1}})
    if (f.offset >= 0 && static_cast<std::uint64_t>(f.offset) + f.bytes > c.point_step)
      return false;
  // width x height fits 64 bits; x point_step might not, so compare against the data instead.
  const std::uint64_t points = static_cast<std::uint64_t>(c.width) * c.height;
  if (points > c.data._length / c.point_step || points * c.point_step != c.data._length)
    return false;
  l->points = static_cast<std::size_t>(points);
  for (std::size_t i = 0; i < l->points; ++i) {
    for (int o : {l->x, l->y, l->z, l->intensity, l->confidence})
      if (o >= 0 && !std::isfinite(cloud_f32(c, i, o))) return false;
  }
  return true;
}

}  // namespace echosight::headset
