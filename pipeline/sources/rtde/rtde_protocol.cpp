#include "pipeline/sources/rtde/rtde_protocol.h"

#include <algorithm>
#include <cstring>

namespace echosight::rtde {

bool is_known_type(std::uint8_t t) noexcept {
  switch (t) {
    case kRequestProtocolVersion:
    case kGetUrcontrolVersion:
    case kTextMessage:
    case kDataPackage:
    case kSetupOutputs:
    case kSetupInputs:
    case kStart:
    case kPause:
      return true;
    default:
      return false;
  }
}

void put_u16(std::uint8_t* p, std::uint16_t v) noexcept {
  p[0] = static_cast<std::uint8_t>(v >> 8);
  p[1] = static_cast<std::uint8_t>(v);
}
void put_u32(std::uint8_t* p, std::uint32_t v) noexcept {
  for (int i = 0; i < 4; ++i) p[i] = static_cast<std::uint8_t>(v >> (24 - 8 * i));
}
void put_f64(std::uint8_t* p, double v) noexcept {
  std::uint64_t u;
  std::memcpy(&u, &v, 8);
  for (int i = 0; i < 8; ++i) p[i] = static_cast<std::uint8_t>(u >> (56 - 8 * i));
}
std::uint16_t get_u16(const std::uint8_t* p) noexcept {
  return static_cast<std::uint16_t>((p[0] << 8) | p[1]);
}
std::uint32_t get_u32(const std::uint8_t* p) noexcept {
  std::uint32_t v = 0;
  for (int i = 0; i < 4; ++i) v = (v << 8) | p[i];
  return v;
}
double get_f64(const std::uint8_t* p) noexcept {
  std::uint64_t u = 0;
  for (int i = 0; i < 8; ++i) u = (u << 8) | p[i];
  double v;
  std::memcpy(&v, &u, 8);
  return v;
}

namespace {

// Header + payload of n bytes; returns the payload pointer or null if it does not fit.
std::uint8_t* begin_packet(std::uint8_t* buf, std::size_t cap, std::uint8_t type,
                           std::size_t n) noexcept {
  const std::size_t size = kHeaderSize + n;
  if (size > cap || size > kMaxPacketSize) return nullptr;
  put_u16(buf, static_cast<std::uint16_t>(size));
  buf[2] = type;
  return buf + kHeaderSize;
}

}  // namespace

std::size_t encode_empty(std::uint8_t* buf, std::size_t cap, std::uint8_t type) noexcept {
  return begin_packet(buf, cap, type, 0) ? kHeaderSize : 0;
}

std::size_t encode_request_protocol_version(std::uint8_t* buf, std::size_t cap,
                                            std::uint16_t version) noexcept {
  std::uint8_t* p = begin_packet(buf, cap, kRequestProtocolVersion, 2);
  if (!p) return 0;
  put_u16(p, version);
  return kHeaderSize + 2;
}

std::size_t encode_setup_outputs(std::uint8_t* buf, std::size_t cap, double frequency_hz,
                                 std::string_view names) noexcept {
  std::uint8_t* p = begin_packet(buf, cap, kSetupOutputs, 8 + names.size());
  if (!p) return 0;
  put_f64(p, frequency_hz);
  std::memcpy(p + 8, names.data(), names.size());
  return kHeaderSize + 8 + names.size();
}

std::size_t encode_text_message(std::uint8_t* buf, std::size_t cap, std::string_view message,
                                std::string_view source, std::uint8_t level) noexcept {
  if (message.size() > 255 || source.size() > 255) return 0;
  const std::size_t n = 1 + message.size() + 1 + source.size() + 1;
  std::uint8_t* p = begin_packet(buf, cap, kTextMessage, n);
  if (!p) return 0;
  *p++ = static_cast<std::uint8_t>(message.size());
  std::memcpy(p, message.data(), message.size());
  p += message.size();
  *p++ = static_cast<std::uint8_t>(source.size());
  std::memcpy(p, source.data(), source.size());
  p += source.size();
  *p = level;
  return kHeaderSize + n;
}

std::size_t encode_accepted(std::uint8_t* buf, std::size_t cap, std::uint8_t type,
                            bool accepted) noexcept {
  std::uint8_t* p = begin_packet(buf, cap, type, 1);
  if (!p) return 0;
  *p = accepted ? 1 : 0;
  return kHeaderSize + 1;
}

std::size_t encode_controller_version(std::uint8_t* buf, std::size_t cap,
                                      const ControllerVersion& v) noexcept {
  std::uint8_t* p = begin_packet(buf, cap, kGetUrcontrolVersion, 16);
  if (!p) return 0;
  put_u32(p, v.major);
  put_u32(p + 4, v.minor);
  put_u32(p + 8, v.bugfix);
  put_u32(p + 12, v.build);
  return kHeaderSize + 16;
}

std::size_t encode_setup_outputs_reply(std::uint8_t* buf, std::size_t cap, std::uint8_t recipe_id,
                                       std::string_view types) noexcept {
  std::uint8_t* p = begin_packet(buf, cap, kSetupOutputs, 1 + types.size());
  if (!p) return 0;
  *p = recipe_id;
  std::memcpy(p + 1, types.data(), types.size());
  return kHeaderSize + 1 + types.size();
}

std::size_t encode_data_package(std::uint8_t* buf, std::size_t cap, std::uint8_t recipe_id,
                                const double* values, std::size_t n) noexcept {
  std::uint8_t* p = begin_packet(buf, cap, kDataPackage, 1 + 8 * n);
  if (!p) return 0;
  *p++ = recipe_id;
  for (std::size_t i = 0; i < n; ++i) put_f64(p + 8 * i, values[i]);
  return kHeaderSize + 1 + 8 * n;
}

bool decode_u8(const PacketView& p, std::uint8_t* v) noexcept {
  if (p.payload_size != 1) return false;
  *v = p.payload[0];
  return true;
}

bool decode_u16(const PacketView& p, std::uint16_t* v) noexcept {
  if (p.payload_size != 2) return false;
  *v = get_u16(p.payload);
  return true;
}

bool decode_controller_version(const PacketView& p, ControllerVersion* v) noexcept {
  if (p.payload_size != 16) return false;
  v->major = get_u32(p.payload);
  v->minor = get_u32(p.payload + 4);
  v->bugfix = get_u32(p.payload + 8);
  v->build = get_u32(p.payload + 12);
  return true;
}

bool decode_setup_outputs(const PacketView& p, double* frequency_hz,
                          std::string_view* names) noexcept {
  if (p.payload_size < 8) return false;
  *frequency_hz = get_f64(p.payload);
  *names = std::string_view(reinterpret_cast<const char*>(p.payload + 8), p.payload_size - 8);
  return true;
}

bool decode_setup_outputs_reply(const PacketView& p, std::uint8_t* recipe_id,
                                std::string_view* types) noexcept {
  if (p.payload_size < 1) return false;
  *recipe_id = p.payload[0];
  *types = std::string_view(reinterpret_cast<const char*>(p.payload + 1), p.payload_size - 1);
  return true;
}

bool decode_text_message(const PacketView& p, TextMessage* m) noexcept {
  const std::uint8_t* q = p.payload;
  std::size_t left = p.payload_size;
  if (left < 1 || left - 1 < q[0]) return false;
  m->message = std::string_view(reinterpret_cast<const char*>(q + 1), q[0]);
  left -= 1 + q[0];
  q += 1 + q[0];
  if (left < 1 || left - 1 < q[0]) return false;
  m->source = std::string_view(reinterpret_cast<const char*>(q + 1), q[0]);
  left -= 1 + q[0];
  q += 1 + q[0];
  if (left != 1) return false;
  m->level = q[0];
  return true;
}

std::size_t type_size(std::string_view t) noexcept {
  if (t == "DOUBLE" || t == "UINT64") return 8;
  if (t == "UINT32" || t == "INT32") return 4;
  if (t == "UINT8" || t == "BOOL") return 1;
  if (t == "VECTOR3D") return 24;
  if (t == "VECTOR6D") return 48;
  if (t == "VECTOR6INT32" || t == "VECTOR6UINT32") return 24;
  return 0;
}

const char* rtde_parse_error_name(RtdeParseError e) noexcept {
  switch (e) {
    case RtdeParseError::kNone:
      return "none";
    case RtdeParseError::kNeedMore:
      return "need_more";
    case RtdeParseError::kGarbage:
      return "garbage";
    case RtdeParseError::kOversized:
      return "oversized";
  }
  return "unknown";
}

std::uint8_t* PacketReader::write_ptr() noexcept {
  // Compact: consumed bytes leave; views handed out before are invalid from here on.
  if (begin_ > 0) {
    std::memmove(buf_, buf_ + begin_, end_ - begin_);
    end_ -= begin_;
    begin_ = 0;
  }
  return buf_ + end_;
}

RtdeParseError PacketReader::next(PacketView* out) noexcept {
  for (;;) {
    if (skip_ > 0) {  // the rest of an oversized packet
      const std::size_t n = std::min(skip_, end_ - begin_);
      begin_ += n;
      skip_ -= n;
      bytes_skipped_ += n;
      if (skip_ > 0) return RtdeParseError::kNeedMore;
    }
    if (end_ - begin_ < kHeaderSize) return RtdeParseError::kNeedMore;
    const std::uint8_t* h = buf_ + begin_;
    const std::size_t size = get_u16(h);
    const std::uint8_t type = h[2];
    // While resynchronising after garbage, an oversized header is not credible either: taking
    // it would throw away up to 64 KiB (seconds of poses) on the word of random bytes.
    if (!is_known_type(type) || size < kHeaderSize || (in_garbage_ && size > kMaxPacketSize)) {
      // Not a header: step one byte and look again; report the stretch once.
      ++begin_;
      ++bytes_skipped_;
      if (!in_garbage_) {
        in_garbage_ = true;
        return RtdeParseError::kGarbage;
      }
      continue;
    }
    if (size > kMaxPacketSize) {
      skip_ = size;
      in_garbage_ = false;
      return RtdeParseError::kOversized;
    }
    if (end_ - begin_ < size) {
      // A whole packet always fits: kBufferSize >= 2 * kMaxPacketSize and write_ptr compacts.
      return RtdeParseError::kNeedMore;
    }
    out->type = type;
    out->payload = h + kHeaderSize;
    out->payload_size = size - kHeaderSize;
    begin_ += size;
    in_garbage_ = false;
    return RtdeParseError::kNone;
  }
}

}  // namespace echosight::rtde
