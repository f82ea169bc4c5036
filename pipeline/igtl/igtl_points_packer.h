#pragma once
// IgtlPointsPacker: a POLYDATA message of points (one vertex cell holding them all), packed in
// a buffer sized at start. Not libopenigtlink's PolyDataMessage: in 1.11 its Pack() leaks the
// info arrays it allocates (igtl_polydata_alloc_info, ~2 bytes a point per message: a map sent
// every second would lose hundreds of MB a day), and an empty one makes its reader allocate
// from uninitialised counts. The layout is OpenIGTLink's (v2 POLYDATA, all big-endian): the
// 58-byte header (version 1, type "POLYDATA", the device name, the time stamp, the body size,
// CRC-64 of the body as libopenigtlink computes it), then npoints, nvertices, size_vertices,
// nlines, size_lines, npolygons, size_polygons, ntriangle_strips, size_triangle_strips,
// nattributes (uint32 each), the points (float32 x y z), the vertex cell (uint32 n, n ids).
// Readers: libopenigtlink's PolyDataMessage::Unpack (IgtlServer test), Slicer's OpenIGTLinkIF.
#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>

#include "pipeline/runtime/clock.h"

namespace echosight {

class IgtlPointsPacker {
 public:
  IgtlPointsPacker(const std::string& device_name, std::size_t max_points);
  // Packs n <= max_points points (get(ctx, i, xyz) in mm); returns the message's size, 0 when
  // n is 0 or too many. The bytes are at data() until the next pack().
  using Getter = void (*)(const void* ctx, std::size_t i, float* xyz_mm);
  std::size_t pack(TimeNs stamp_ns, std::size_t n, Getter get, const void* ctx) noexcept;
  const std::uint8_t* data() const noexcept { return buf_.get(); }
  std::size_t max_points() const noexcept { return max_; }

 private:
  char device_[20] = {};
  std::size_t max_;
  std::unique_ptr<std::uint8_t[]> buf_;
};

}  // namespace echosight
