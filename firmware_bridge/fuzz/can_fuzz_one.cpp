#include "firmware_bridge/fuzz/can_fuzz_one.h"

#include <cmath>
#include <cstring>

#include "firmware_bridge/host/can_decoder.h"
#include "firmware_bridge/host/candump_log.h"
#include "firmware_bridge/host/socketcan.h"

namespace echosight::can {

namespace {
bool pose_is_valid(const PoseReading& p) noexcept {
  double n2 = 0;
  for (double q : p.orientation_xyzw) {
    if (!std::isfinite(q)) return false;
    n2 += q * q;
  }
  for (double x : p.position_m)
    if (!std::isfinite(x) || std::fabs(x) > 4.0) return false;
  return std::fabs(n2 - 1.0) <= 1e-4;
}
}  // namespace

int can_fuzz_one(const std::uint8_t* data, std::size_t size) noexcept {
  CanDecoder dec;
  int events = 0;
  std::size_t i = 0;
  while (i + 4 <= size) {
    CanFrame f;
    const std::uint8_t fl = data[i];
    f.flags = fl & 0x3F;
    f.id = static_cast<std::uint32_t>(data[i + 1] | (data[i + 2] << 8));
    if (fl & 0x40) f.id = 0x100 + (f.id % 0x20);  // steer towards our identifiers
    if (fl & 0x80) f.id = 0x700;
    int len = data[i + 3] % 65;
    i += 4;
    if (static_cast<std::size_t>(len) > size - i) len = static_cast<int>(size - i);
    f.len = static_cast<std::uint8_t>(len);
    std::memcpy(f.data, data + i, static_cast<std::size_t>(len));
    i += static_cast<std::size_t>(len);
    const DecodedEvent e = dec.decode(f);
    if (e.kind == DecodedEvent::Kind::kPose && !pose_is_valid(e.pose)) return -1;
    if (e.kind != DecodedEvent::Kind::kNothing) ++events;
  }
  // The same bytes as a candump line and as a kernel frame.
  char line[300];
  const std::size_t n = size < sizeof line - 1 ? size : sizeof line - 1;
  std::memcpy(line, data, n);
  line[n] = '\0';
  LogRecord r;
  const char* err = nullptr;
  if (parse_candump(line, &r, &err)) {
    char back[256];
    format_candump(r, back, sizeof back);
    ++events;
  }
  CanFrame w;
  if (size == 16 || size == 72) events += SocketCan::from_wire(data, static_cast<int>(size), &w);
  return events;
}

bool can_fuzz_append(const CanFrame& f, std::uint8_t* out, std::size_t cap,
                     std::size_t* used) noexcept {
  const std::size_t need = 4 + f.len;
  if (f.len > CanFrame::kMaxData || cap - *used < need) return false;
  std::uint8_t* p = out + *used;
  p[0] = f.flags & 0x3F;
  p[1] = static_cast<std::uint8_t>(f.id & 0xFF);
  p[2] = static_cast<std::uint8_t>((f.id >> 8) & 0xFF);
  p[3] = f.len;
  std::memcpy(p + 4, f.data, f.len);
  *used += need;
  return true;
}

}  // namespace echosight::can
