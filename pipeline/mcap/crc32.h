#pragma once
// CRC-32 (IEEE 802.3, reflected, polynomial 0xEDB88320): the checksum MCAP uses for chunks,
// attachments and the summary section, computed by zlib's crc32 (crc32.cpp says why); no
// allocation.
#include <cstddef>
#include <cstdint>

namespace echosight::mcap {

// Running form: crc = crc32_update(crc32_init(), ...); result = crc32_final(crc).
constexpr std::uint32_t crc32_init() noexcept { return 0xFFFFFFFFu; }
std::uint32_t crc32_update(std::uint32_t crc, const void* data, std::size_t n) noexcept;
constexpr std::uint32_t crc32_final(std::uint32_t crc) noexcept { return crc ^ 0xFFFFFFFFu; }
inline std::uint32_t crc32(const void* data, std::size_t n) noexcept {
  return crc32_final(crc32_update(crc32_init(), data, n));
}

}  // namespace echosight::mcap
