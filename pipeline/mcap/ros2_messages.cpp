#include "pipeline/mcap/ros2_messages.h"

#include <cstring>

#include "pipeline/mcap/cdr_writer.h"

namespace echosight::mcap {

namespace {

#define ES_SEP "================================================================================\n"
// The definitions every message with a std_msgs/Header carries after its own fields.
#define ES_HEADER_DEPS                  \
  ES_SEP                                \
      "MSG: std_msgs/Header\n"          \
      "builtin_interfaces/Time stamp\n" \
      "string frame_id\n" ES_SEP        \
      "MSG: builtin_interfaces/Time\n"  \
      "int32 sec\n"                     \
      "uint32 nanosec\n"

const Ros2Schema kImage{"sensor_msgs/msg/Image",
                        "std_msgs/Header header\n"
                        "uint32 height\n"
                        "uint32 width\n"
                        "string encoding\n"
                        "uint8 is_bigendian\n"
                        "uint32 step\n"
                        "uint8[] data\n" ES_HEADER_DEPS};

const Ros2Schema kPoseStamped{"geometry_msgs/msg/PoseStamped",
                              "std_msgs/Header header\n"
                              "geometry_msgs/Pose pose\n" ES_HEADER_DEPS ES_SEP
                              "MSG: geometry_msgs/Pose\n"
                              "geometry_msgs/Point position\n"
                              "geometry_msgs/Quaternion orientation\n" ES_SEP
                              "MSG: geometry_msgs/Point\n"
                              "float64 x\n"
                              "float64 y\n"
                              "float64 z\n" ES_SEP
                              "MSG: geometry_msgs/Quaternion\n"
                              "float64 x 0\n"
                              "float64 y 0\n"
                              "float64 z 0\n"
                              "float64 w 1\n"};

const Ros2Schema kPointCloud2{"sensor_msgs/msg/PointCloud2",
                              "std_msgs/Header header\n"
                              "uint32 height\n"
                              "uint32 width\n"
                              "sensor_msgs/PointField[] fields\n"
                              "bool is_bigendian\n"
                              "uint32 point_step\n"
                              "uint32 row_step\n"
                              "uint8[] data\n"
                              "bool is_dense\n" ES_HEADER_DEPS ES_SEP
                              "MSG: sensor_msgs/PointField\n"
                              "uint8 INT8    = 1\n"
                              "uint8 UINT8   = 2\n"
                              "uint8 INT16   = 3\n"
                              "uint8 UINT16  = 4\n"
                              "uint8 INT32   = 5\n"
                              "uint8 UINT32  = 6\n"
                              "uint8 FLOAT32 = 7\n"
                              "uint8 FLOAT64 = 8\n"
                              "string name\n"
                              "uint32 offset\n"
                              "uint8  datatype\n"
                              "uint32 count\n"};

const Ros2Schema kString{"std_msgs/msg/String", "string data\n"};

const Ros2Schema kCanFdFrame{"ros2_socketcan_msgs/msg/FdFrame",
                             "std_msgs/Header header\n"
                             "uint32 id\n"
                             "bool is_extended\n"
                             "bool is_error\n"
                             "uint8 len\n"
                             "uint8[] data\n" ES_HEADER_DEPS};

#undef ES_HEADER_DEPS
#undef ES_SEP

// CDR cursor for the decoders: alignment relative to the byte after the encapsulation.
struct CdrCursor {
  const std::uint8_t* p;
  std::size_t n, i = 4;
  bool ok = true;
  bool need(std::size_t k) {
    if (!ok || n < i || n - i < k) ok = false;
    return ok;
  }
  void align(std::size_t a) {
    const std::size_t off = (i - 4) % a;
    if (off) i += a - off;
  }
  std::uint32_t u32() {
    align(4);
    if (!need(4)) return 0;
    std::uint32_t v = 0;
    for (int b = 0; b < 4; ++b) v |= static_cast<std::uint32_t>(p[i + b]) << (8 * b);
    i += 4;
    return v;
  }
  std::uint8_t u8() {
    if (!need(1)) return 0;
    return p[i++];
  }
  double f64() {
    align(8);
    if (!need(8)) return 0;
    std::uint64_t v = 0;
    for (int b = 0; b < 8; ++b) v |= static_cast<std::uint64_t>(p[i + b]) << (8 * b);
    i += 8;
    double d;
    std::memcpy(&d, &v, 8);
    return d;
  }
  std::string_view string() {
    const std::uint32_t len = u32();
    if (len == 0 || !need(len)) {
      ok = false;
      return {};
    }
    std::string_view s(reinterpret_cast<const char*>(p + i), len - 1);
    i += len;
    return s;
  }
  std::int64_t stamp() {
    const auto sec = static_cast<std::int32_t>(u32());
    const std::uint32_t ns = u32();
    if (ns >= 1'000'000'000u) ok = false;
    return static_cast<std::int64_t>(sec) * 1'000'000'000 + ns;
  }
};

bool little_endian_cdr(const std::uint8_t* body, std::size_t n) {
  return n >= 4 && body[0] == 0x00 && body[1] == 0x01;
}

}  // namespace

const Ros2Schema& image_schema() { return kImage; }
const Ros2Schema& pose_stamped_schema() { return kPoseStamped; }
const Ros2Schema& point_cloud2_schema() { return kPointCloud2; }
const Ros2Schema& string_schema() { return kString; }
const Ros2Schema& can_fd_frame_schema() { return kCanFdFrame; }

std::size_t image_bound(int width, int height) {
  return 64 + static_cast<std::size_t>(width) * static_cast<std::size_t>(height);
}
std::size_t pose_stamped_bound() { return 128; }
std::size_t point_cloud2_bound(std::size_t points, int fields) {
  return 96 + static_cast<std::size_t>(fields) * 32 + points * static_cast<std::size_t>(fields) * 4;
}

void encode_image(ByteWriter* w, std::int64_t stamp_ns, int width, int height,
                  const std::uint8_t* grey) noexcept {
  CdrWriter c(w);
  c.header(stamp_ns, "image");
  c.u32(static_cast<std::uint32_t>(height));
  c.u32(static_cast<std::uint32_t>(width));
  c.string("mono8");
  c.u8(0);
  c.u32(static_cast<std::uint32_t>(width));
  const std::size_t n = static_cast<std::size_t>(width) * static_cast<std::size_t>(height);
  if (std::uint8_t* d = c.bytes(static_cast<std::uint32_t>(n))) std::memcpy(d, grey, n);
}

void encode_pose_stamped(ByteWriter* w, std::int64_t stamp_ns, const double position_m[3],
                         const double xyzw[4]) noexcept {
  CdrWriter c(w);
  c.header(stamp_ns, "base");
  for (int i = 0; i < 3; ++i) c.f64(position_m[i]);
  for (int i = 0; i < 4; ++i) c.f64(xyzw[i]);
}

void encode_point_cloud2(ByteWriter* w, std::int64_t stamp_ns, const char* frame_id,
                         std::size_t points, PointGetter get, const void* ctx,
                         const char* const* fields, int n_fields) noexcept {
  CdrWriter c(w);
  c.header(stamp_ns, frame_id);
  c.u32(1);
  c.u32(static_cast<std::uint32_t>(points));
  c.u32(static_cast<std::uint32_t>(n_fields));
  for (int f = 0; f < n_fields; ++f) {
    c.string(fields[f]);
    c.u32(static_cast<std::uint32_t>(4 * f));
    c.u8(7);  // FLOAT32
    c.u32(1);
  }
  c.boolean(false);
  const auto step = static_cast<std::uint32_t>(4 * n_fields);
  c.u32(step);
  c.u32(static_cast<std::uint32_t>(points) * step);
  std::uint8_t* d = c.bytes(static_cast<std::uint32_t>(points) * step);
  if (d) {
    float v[16] = {};
    for (std::size_t i = 0; i < points; ++i) {
      get(ctx, i, v);
      std::memcpy(d + i * step, v, step);
    }
  }
  c.boolean(true);
}

void encode_string(ByteWriter* w, std::string_view text) noexcept {
  CdrWriter c(w);
  c.string(text);
}

void encode_can_frame(ByteWriter* w, std::int64_t stamp_ns, std::uint32_t id, std::uint8_t flags,
                      const std::uint8_t* data, std::uint8_t len) noexcept {
  CdrWriter c(w);
  c.header(stamp_ns, (flags & 0x01) ? "canfd" : "can");
  c.u32(id);
  c.boolean((flags & 0x08) != 0);
  c.boolean((flags & 0x20) != 0);
  c.u8(len);
  if (std::uint8_t* d = c.bytes(len)) std::memcpy(d, data, len);
}

bool decode_image(const std::uint8_t* body, std::size_t n, ImageView* out,
                  const char** why) noexcept {
  if (!little_endian_cdr(body, n)) return *why = "not little-endian CDR", false;
  CdrCursor c{body, n};
  out->stamp_ns = c.stamp();
  (void)c.string();  // frame_id
  out->height = c.u32();
  out->width = c.u32();
  out->encoding = c.string();
  (void)c.u8();  // is_bigendian
  out->step = c.u32();
  out->size = c.u32();
  if (!c.ok || !c.need(out->size)) return *why = "Image body cut short", false;
  out->data = body + c.i;
  if (static_cast<std::uint64_t>(out->step) * out->height > out->size || out->step < out->width)
    return *why = "Image data shorter than step x height", false;
  return true;
}

bool decode_pose_stamped(const std::uint8_t* body, std::size_t n, PoseView* out,
                         const char** why) noexcept {
  if (!little_endian_cdr(body, n)) return *why = "not little-endian CDR", false;
  CdrCursor c{body, n};
  out->stamp_ns = c.stamp();
  (void)c.string();
  for (double& v : out->position_m) v = c.f64();
  for (double& v : out->xyzw) v = c.f64();
  if (!c.ok) return *why = "PoseStamped body cut short", false;
  return true;
}

}  // namespace echosight::mcap
