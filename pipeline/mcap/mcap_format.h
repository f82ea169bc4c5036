#pragma once
// The MCAP container's constants (https://mcap.dev/spec, major version 0): the magic that opens
// and closes a file, and the record opcodes. Every record is <opcode u8><content length u64>
// <content>, little-endian; strings are <u32 length><bytes>, maps and arrays <u32 byte length>
// <entries>. docs/file-formats.md lists what echosight writes.
#include <cstdint>

namespace echosight::mcap {

inline constexpr std::uint8_t kMagic[8] = {0x89, 'M', 'C', 'A', 'P', '0', '\r', '\n'};

enum class Op : std::uint8_t {
  kHeader = 0x01,
  kFooter = 0x02,
  kSchema = 0x03,
  kChannel = 0x04,
  kMessage = 0x05,
  kChunk = 0x06,
  kMessageIndex = 0x07,
  kChunkIndex = 0x08,
  kAttachment = 0x09,
  kAttachmentIndex = 0x0A,
  kStatistics = 0x0B,
  kMetadata = 0x0C,
  kMetadataIndex = 0x0D,
  kSummaryOffset = 0x0E,
  kDataEnd = 0x0F,
};

// A Message record's fixed part: channel u16, sequence u32, log_time u64, publish_time u64.
inline constexpr std::size_t kMessageFixedBytes = 2 + 4 + 8 + 8;
// opcode + content length.
inline constexpr std::size_t kRecordPrefixBytes = 1 + 8;

}  // namespace echosight::mcap
