#pragma once
// ByteWriter: little-endian fields appended to a caller's fixed buffer, as MCAP records and
// CDR messages lay them out. Never allocates: a write past the end sets overflow() and is
// dropped, so a caller checks once after building a record.
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <string_view>

namespace echosight::mcap {

class ByteWriter {
 public:
  ByteWriter(std::uint8_t* buf, std::size_t capacity) noexcept : buf_(buf), cap_(capacity) {}

  std::size_t size() const noexcept { return n_; }
  bool overflow() const noexcept { return overflow_; }
  std::uint8_t* data() noexcept { return buf_; }
  // Where the next byte goes (nullptr once out of room for `want` bytes).
  std::uint8_t* reserve(std::size_t want) noexcept {
    if (overflow_ || cap_ - n_ < want) {
      overflow_ = true;
      return nullptr;
    }
    std::uint8_t* p = buf_ + n_;
    n_ += want;
    return p;
  }

  void u8(std::uint8_t v) noexcept { raw(&v, 1); }
  void u16(std::uint16_t v) noexcept { le(v); }
  void u32(std::uint32_t v) noexcept { le(v); }
  void u64(std::uint64_t v) noexcept { le(v); }
  void i32(std::int32_t v) noexcept { le(static_cast<std::uint32_t>(v)); }
  void f32(float v) noexcept {
    std::uint32_t u;
    std::memcpy(&u, &v, 4);
    le(u);
  }
  void f64(double v) noexcept {
    std::uint64_t u;
    std::memcpy(&u, &v, 8);
    le(u);
  }
  void raw(const void* p, std::size_t n) noexcept {
    if (n == 0) return;
    if (std::uint8_t* d = reserve(n)) std::memcpy(d, p, n);
  }
  // MCAP string: uint32 byte length, then the bytes (no terminator).
  void str(std::string_view s) noexcept {
    u32(static_cast<std::uint32_t>(s.size()));
    raw(s.data(), s.size());
  }
  // Overwrite a field already written (record lengths known only at the end).
  void patch_u64(std::size_t at, std::uint64_t v) noexcept {
    if (at + 8 <= n_)
      for (int i = 0; i < 8; ++i) buf_[at + i] = static_cast<std::uint8_t>(v >> (8 * i));
  }
  void patch_u32(std::size_t at, std::uint32_t v) noexcept {
    if (at + 4 <= n_)
      for (int i = 0; i < 4; ++i) buf_[at + i] = static_cast<std::uint8_t>(v >> (8 * i));
  }
  void rewind(std::size_t to) noexcept {
    if (to <= n_) n_ = to;
    overflow_ = false;
  }

 private:
  template <class U>
  void le(U v) noexcept {
    if (std::uint8_t* d = reserve(sizeof(U)))
      for (std::size_t i = 0; i < sizeof(U); ++i) d[i] = static_cast<std::uint8_t>(v >> (8 * i));
  }
  std::uint8_t* buf_;
  std::size_t cap_;
  std::size_t n_ = 0;
  bool overflow_ = false;
};

}  // namespace echosight::mcap
