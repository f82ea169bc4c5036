#pragma once
// CdrWriter: a ROS 2 message body in plain little-endian CDR (XCDR1), as rmw / rosbag2 store
// it: the 4-byte encapsulation header (CDR_LE: 00 01 00 00), then every field aligned to its
// own size relative to the byte after that header. Strings: uint32 length counting the
// terminating NUL, the bytes, NUL. Sequences: uint32 element count, then the elements.
// Writes into a ByteWriter (no allocation); the writer's overflow() tells of a short buffer.
#include <cstdint>
#include <string_view>

#include "pipeline/mcap/byte_writer.h"

namespace echosight::mcap {

class CdrWriter {
 public:
  explicit CdrWriter(ByteWriter* w) noexcept : w_(w) {
    const std::uint8_t header[4] = {0x00, 0x01, 0x00, 0x00};
    w_->raw(header, 4);
    origin_ = w_->size();
  }
  void u8(std::uint8_t v) noexcept { w_->u8(v); }
  void boolean(bool v) noexcept { w_->u8(v ? 1 : 0); }
  void u32(std::uint32_t v) noexcept { align(4), w_->u32(v); }
  void i32(std::int32_t v) noexcept { align(4), w_->i32(v); }
  void f64(double v) noexcept { align(8), w_->f64(v); }
  void string(std::string_view s) noexcept {
    u32(static_cast<std::uint32_t>(s.size() + 1));
    w_->raw(s.data(), s.size());
    w_->u8(0);
  }
  // builtin_interfaces/Time from CLOCK_MONOTONIC ns (the run's one time base).
  void time(std::int64_t ns) noexcept {
    i32(static_cast<std::int32_t>(ns / 1'000'000'000));
    u32(static_cast<std::uint32_t>(ns % 1'000'000'000));
  }
  // std_msgs/Header.
  void header(std::int64_t stamp_ns, std::string_view frame_id) noexcept {
    time(stamp_ns);
    string(frame_id);
  }
  // uint8[]: the count, then room for n bytes returned for the caller to fill (nullptr when
  // the buffer is too short).
  std::uint8_t* bytes(std::uint32_t n) noexcept {
    u32(n);
    return w_->reserve(n);
  }

 private:
  void align(std::size_t a) noexcept {
    const std::size_t off = (w_->size() - origin_) % a;
    for (std::size_t i = off ? a - off : 0; i > 0; --i) w_->u8(0);
  }
  ByteWriter* w_;
  std::size_t origin_ = 0;
};

}  // namespace echosight::mcap
