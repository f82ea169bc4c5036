#pragma once
// The ROS 2 messages echosight records (ros2msg schemas, CDR bodies), chosen so Foxglove,
// rosbag2 (`ros2 bag info`) and any MCAP/ROS 2 tool read a session without echosight's code:
//   sensor_msgs/msg/Image        the raw fan frames (mono8), stamped with the capture time
//   geometry_msgs/msg/PoseStamped the tracked frame's pose (TrackedToBase, metres)
//   sensor_msgs/msg/PointCloud2  per-frame echo points and scene snapshots (x, y, z float32,
//                                plus intensity / confidence)
//   std_msgs/msg/String          the status report (JSON text)
// Stamps are CLOCK_MONOTONIC (the run's one time base), as builtin_interfaces/Time.
// Encoders write into a ByteWriter (no allocation); decoders read the two message kinds a
// replay needs, bounds-checked (false on a malformed body).
#include <cstdint>
#include <string_view>

#include "pipeline/mcap/byte_writer.h"

namespace echosight::mcap {

struct Ros2Schema {
  const char* name;       // e.g. "sensor_msgs/msg/Image"
  std::string_view text;  // the .msg text with its dependencies (MCAP's ros2msg concatenation)
};
const Ros2Schema& image_schema();
const Ros2Schema& pose_stamped_schema();
const Ros2Schema& point_cloud2_schema();
const Ros2Schema& string_schema();
const Ros2Schema& can_fd_frame_schema();  // ros2_socketcan_msgs/msg/FdFrame

// Upper bounds of the encoded sizes (for McapWriter::begin_message).
std::size_t image_bound(int width, int height);
std::size_t pose_stamped_bound();
std::size_t point_cloud2_bound(std::size_t points, int fields);

void encode_image(ByteWriter* w, std::int64_t stamp_ns, int width, int height,
                  const std::uint8_t* grey) noexcept;
void encode_pose_stamped(ByteWriter* w, std::int64_t stamp_ns, const double position_m[3],
                         const double xyzw[4]) noexcept;
// Points as float32 fields named by `fields` (e.g. {"x","y","z","intensity"}); get(ctx, i, out)
// writes point i's n_fields values.
using PointGetter = void (*)(const void* ctx, std::size_t i, float* out);
void encode_point_cloud2(ByteWriter* w, std::int64_t stamp_ns, const char* frame_id,
                         std::size_t points, PointGetter get, const void* ctx,
                         const char* const* fields, int n_fields) noexcept;
void encode_string(ByteWriter* w, std::string_view text) noexcept;
// ros2_socketcan_msgs/msg/FdFrame (classic frames too: len 0..8). flags as can_frame.h.
void encode_can_frame(ByteWriter* w, std::int64_t stamp_ns, std::uint32_t id, std::uint8_t flags,
                      const std::uint8_t* data, std::uint8_t len) noexcept;

struct ImageView {
  std::int64_t stamp_ns = 0;
  std::uint32_t width = 0, height = 0, step = 0;
  std::string_view encoding;
  const std::uint8_t* data = nullptr;
  std::uint32_t size = 0;
};
// False (and *why set) on a body that is not a well-formed Image.
bool decode_image(const std::uint8_t* body, std::size_t n, ImageView* out,
                  const char** why) noexcept;

struct PoseView {
  std::int64_t stamp_ns = 0;
  double position_m[3] = {0, 0, 0};
  double xyzw[4] = {0, 0, 0, 1};
};
bool decode_pose_stamped(const std::uint8_t* body, std::size_t n, PoseView* out,
                         const char** why) noexcept;

}  // namespace echosight::mcap
