#include "pipeline/mcap/crc32.h"

#include <zlib.h>

namespace echosight::mcap {

// zlib's crc32 is the same checksum, about 13x faster than a byte table here (6.2 GB/s against
// 0.46 GB/s on the development VM, 2026-12-24): on 60 frames/s of images the chunk CRC was half
// of the recorder's CPU. zlib takes and returns the finalised value; the running value here is
// the inverted one, so it is converted both ways.
std::uint32_t crc32_update(std::uint32_t crc, const void* data, std::size_t n) noexcept {
  uLong c = crc ^ 0xFFFFFFFFu;
  const auto* p = static_cast<const Bytef*>(data);
  while (n > 0) {
    const uInt k = n > (1u << 30) ? (1u << 30) : static_cast<uInt>(n);
    c = ::crc32(c, p, k);
    p += k;
    n -= k;
  }
  return static_cast<std::uint32_t>(c) ^ 0xFFFFFFFFu;
}

}  // namespace echosight::mcap
