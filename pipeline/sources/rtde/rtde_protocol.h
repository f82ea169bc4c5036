#pragma once
// RTDE (Universal Robots Real-Time Data Exchange, TCP port 30004) protocol version 2: packet
// framing, encoders and decoders, shared by the client (RtdePoseSource) and the robot
// simulator (RtdeRobotSim). Layouts follow UR's public "Real-Time Data Exchange (RTDE) Guide":
//
//   header        uint16 size (whole packet, header included), uint8 type; big-endian
//   'V' request   uint16 protocol version          reply  uint8 accepted
//   'v' request   (empty)                          reply  uint32 major, minor, bugfix, build
//   'O' request   double frequency, char[] names   reply  uint8 recipe id, char[] types
//                 (comma-separated)                       (comma-separated; "NOT_FOUND" for an
//                                                         unknown name, recipe id 0 then)
//   'S' / 'P'     (empty)                          reply  uint8 accepted
//   'U'           uint8 recipe id, then the recipe's fields packed big-endian (DOUBLE = 8 bytes,
//                 VECTOR6D = 6 doubles, ...)
//   'M' (v2)      uint8 n, char[n] message, uint8 m, char[m] source, uint8 warning level
//
// Contract: everything here works on caller buffers: no allocation, no exceptions, never reads
// or writes outside the given bounds. PacketReader never crashes on garbage, truncated or
// oversized input: it reports each broken stretch once (RtdeParseError) and resynchronises.
#include <cstddef>
#include <cstdint>
#include <string_view>

#include "pipeline/sources/rtde/rtde_address.h"  // kDefaultPort

namespace echosight::rtde {

constexpr std::uint16_t kProtocolVersion = 2;
constexpr std::size_t kHeaderSize = 3;
// Largest packet accepted. A setup reply naming a few dozen fields and a data package of any
// sensible recipe are far below; the protocol's own limit is 65535.
constexpr std::size_t kMaxPacketSize = 2048;

enum PacketType : std::uint8_t {
  kRequestProtocolVersion = 'V',
  kGetUrcontrolVersion = 'v',
  kTextMessage = 'M',
  kDataPackage = 'U',
  kSetupOutputs = 'O',
  kSetupInputs = 'I',
  kStart = 'S',
  kPause = 'P',
};
bool is_known_type(std::uint8_t t) noexcept;

enum WarningLevel : std::uint8_t { kException = 0, kError = 1, kWarning = 2, kInfo = 3 };

struct ControllerVersion {
  std::uint32_t major = 0, minor = 0, bugfix = 0, build = 0;
};

struct PacketView {
  std::uint8_t type = 0;
  const std::uint8_t* payload = nullptr;
  std::size_t payload_size = 0;
};

// Big-endian scalars.
void put_u16(std::uint8_t* p, std::uint16_t v) noexcept;
void put_u32(std::uint8_t* p, std::uint32_t v) noexcept;
void put_f64(std::uint8_t* p, double v) noexcept;
std::uint16_t get_u16(const std::uint8_t* p) noexcept;
std::uint32_t get_u32(const std::uint8_t* p) noexcept;
double get_f64(const std::uint8_t* p) noexcept;

// Encoders: write one whole packet into buf (capacity cap); return its size, 0 if it does not
// fit (or exceeds kMaxPacketSize).
std::size_t encode_empty(std::uint8_t* buf, std::size_t cap, std::uint8_t type) noexcept;
std::size_t encode_request_protocol_version(std::uint8_t* buf, std::size_t cap,
                                            std::uint16_t version) noexcept;
std::size_t encode_setup_outputs(std::uint8_t* buf, std::size_t cap, double frequency_hz,
                                 std::string_view names) noexcept;
std::size_t encode_text_message(std::uint8_t* buf, std::size_t cap, std::string_view message,
                                std::string_view source, std::uint8_t level) noexcept;
// Replies (the robot's side).
std::size_t encode_accepted(std::uint8_t* buf, std::size_t cap, std::uint8_t type,
                            bool accepted) noexcept;
std::size_t encode_controller_version(std::uint8_t* buf, std::size_t cap,
                                      const ControllerVersion& v) noexcept;
std::size_t encode_setup_outputs_reply(std::uint8_t* buf, std::size_t cap, std::uint8_t recipe_id,
                                       std::string_view types) noexcept;
std::size_t encode_data_package(std::uint8_t* buf, std::size_t cap, std::uint8_t recipe_id,
                                const double* values, std::size_t n) noexcept;

// Decoders: false when the payload has the wrong size or shape. string_views point into the
// packet.
bool decode_u8(const PacketView& p, std::uint8_t* v) noexcept;
bool decode_u16(const PacketView& p, std::uint16_t* v) noexcept;
bool decode_controller_version(const PacketView& p, ControllerVersion* v) noexcept;
bool decode_setup_outputs(const PacketView& p, double* frequency_hz,
                          std::string_view* names) noexcept;
bool decode_setup_outputs_reply(const PacketView& p, std::uint8_t* recipe_id,
                                std::string_view* types) noexcept;
struct TextMessage {
  std::string_view message, source;
  std::uint8_t level = kInfo;
};
bool decode_text_message(const PacketView& p, TextMessage* m) noexcept;

// Size in bytes of one RTDE type name ("DOUBLE", "VECTOR6D", ...); 0 if unknown.
std::size_t type_size(std::string_view type) noexcept;

enum class RtdeParseError : std::uint8_t {
  kNone = 0,
  kNeedMore,   // no whole packet buffered yet (not an error)
  kGarbage,    // bytes that are no packet header (unknown type, size < 3): skipped to the
               // next plausible header
  kOversized,  // header announced more than kMaxPacketSize: the packet is skipped whole
               // (while resynchronising after garbage such a header counts as garbage)
};
const char* rtde_parse_error_name(RtdeParseError e) noexcept;

// Stream framing over a fixed buffer. Producer: write_ptr()/write_space() then commit(n) with
// the bytes received. Consumer: next() until kNeedMore. A view from next() stays valid until
// the next commit() / write_ptr() call (the buffer is compacted there).
class PacketReader {
 public:
  static constexpr std::size_t kBufferSize = 4 * kMaxPacketSize;

  std::uint8_t* write_ptr() noexcept;
  std::size_t write_space() const noexcept { return kBufferSize - end_; }
  void commit(std::size_t n) noexcept { end_ += n <= write_space() ? n : write_space(); }
  void clear() noexcept { begin_ = end_ = skip_ = 0; }

  RtdeParseError next(PacketView* out) noexcept;
  std::uint64_t bytes_skipped() const noexcept { return bytes_skipped_; }

 private:
  std::uint8_t buf_[kBufferSize];
  std::size_t begin_ = 0, end_ = 0;
  std::size_t skip_ = 0;  // bytes of an oversized packet still to discard
  bool in_garbage_ = false;
  std::uint64_t bytes_skipped_ = 0;
};

}  // namespace echosight::rtde
