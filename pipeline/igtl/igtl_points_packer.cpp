#include "pipeline/igtl/igtl_points_packer.h"

#include <igtl_header.h>
#include <igtl_util.h>

#include <algorithm>
#include <cstring>

namespace echosight {

namespace {

constexpr std::size_t kHeader = 58, kPolyHeader = 40;

void be32(std::uint8_t* p, std::uint32_t v) {
  p[0] = static_cast<std::uint8_t>(v >> 24);
  p[1] = static_cast<std::uint8_t>(v >> 16);
  p[2] = static_cast<std::uint8_t>(v >> 8);
  p[3] = static_cast<std::uint8_t>(v);
}

}  // namespace

IgtlPointsPacker::IgtlPointsPacker(const std::string& device_name, std::size_t max_points)
    : max_(max_points),
      buf_(new std::uint8_t[kHeader + kPolyHeader + 12 * max_points + 4 * (max_points + 1)]) {
  // 20 bytes, NUL-padded; a 20-character name fills it (config checks 1..20).
  std::memcpy(device_, device_name.data(), std::min(device_name.size(), sizeof device_));
}

std::size_t IgtlPointsPacker::pack(TimeNs stamp_ns, std::size_t n, Getter get,
                                   const void* ctx) noexcept {
  if (n == 0 || n > max_) return 0;
  std::uint8_t* body = buf_.get() + kHeader;
  const auto n32 = static_cast<std::uint32_t>(n);
  const std::uint32_t size_vertices = 4 * (n32 + 1);
  const std::uint32_t fields[10] = {n32, 1, size_vertices, 0, 0, 0, 0, 0, 0, 0};
  for (int i = 0; i < 10; ++i) be32(body + 4 * i, fields[i]);
  std::uint8_t* p = body + kPolyHeader;
  float xyz[3];
  for (std::size_t i = 0; i < n; ++i, p += 12) {
    get(ctx, i, xyz);
    for (int k = 0; k < 3; ++k) {
      std::uint32_t u;
      std::memcpy(&u, &xyz[k], 4);
      be32(p + 4 * k, u);
    }
  }
  be32(p, n32);
  p += 4;
  for (std::uint32_t i = 0; i < n32; ++i, p += 4) be32(p, i);
  const std::size_t body_size = static_cast<std::size_t>(p - body);

  igtl_header h{};
  h.version = IGTL_HEADER_VERSION;
  std::memcpy(h.name, "POLYDATA", 8);
  std::memcpy(h.device_name, device_, sizeof device_);
  // Seconds in the high word, the fraction of a second in 1/2^32 in the low one.
  h.timestamp = (static_cast<igtl_uint64>(stamp_ns / kNsPerSecond) << 32) |
                igtl_nanosec_to_frac(static_cast<igtl_uint32>(stamp_ns % kNsPerSecond));
  h.body_size = body_size;
  h.crc = crc64(body, body_size, 0);
  igtl_header_convert_byte_order(&h);
  std::memcpy(buf_.get(), &h, kHeader);
  return kHeader + body_size;
}

}  // namespace echosight
