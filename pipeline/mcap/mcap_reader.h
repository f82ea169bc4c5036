#pragma once
// McapReader: reads an MCAP file front to back, the way a replay needs it (and the way a file
// cut short by a crash must be read): records in file order, chunks decompressed (zstd or
// plain) and their CRCs checked, messages handed out one by one. No summary or index is
// needed, so a truncated file is read up to its last complete record.
//
// Contract
// - Constructed on the main thread; throws std::runtime_error naming the path when the file
//   cannot be opened or is not MCAP (no magic).
// - next() never throws or crashes on bad input: at the first damage (a record cut short, a
//   length past the end of its chunk, a CRC mismatch, an unknown compression) it returns false
//   and damage() names the byte offset and the reason. A file that ends without its footer is
//   "truncated"; one that ends with footer and magic is complete().
// - Buffers grow to the largest record and chunk seen, then stay: reading a recording's frames
//   allocates only while the first chunks are read.
#include <cstdint>
#include <cstdio>
#include <memory>
#include <string>
#include <utility>
#include <vector>

namespace echosight::mcap {

struct SchemaInfo {
  std::uint16_t id = 0;
  std::string name, encoding, data;
};
struct ChannelInfo {
  std::uint16_t id = 0, schema_id = 0;
  std::string topic, message_encoding;
};
struct AttachmentInfo {
  std::string name, media_type, data;
  std::uint64_t log_time = 0;
};
struct MetadataInfo {
  std::string name;
  std::vector<std::pair<std::string, std::string>> entries;
};
struct MessageView {
  std::uint16_t channel = 0;
  std::uint32_t sequence = 0;
  std::uint64_t log_time = 0, publish_time = 0;
  const std::uint8_t* data = nullptr;  // valid until the next call of next()
  std::size_t size = 0;
};

class McapReader {
 public:
  explicit McapReader(const std::string& path);
  // From memory (the fuzz target): the bytes are copied.
  McapReader(const std::uint8_t* data, std::size_t size);
  ~McapReader();
  McapReader(const McapReader&) = delete;
  McapReader& operator=(const McapReader&) = delete;

  // The next message of any channel; false at the end of the data or at damage.
  bool next(MessageView* m) noexcept;

  // Known so far (schemas and channels precede their messages).
  const std::vector<SchemaInfo>& schemas() const { return schemas_; }
  const std::vector<ChannelInfo>& channels() const { return channels_; }
  const std::vector<AttachmentInfo>& attachments() const { return attachments_; }
  const std::vector<MetadataInfo>& metadata() const { return metadata_; }
  // The channel with this topic, or nullptr.
  const ChannelInfo* channel(const std::string& topic) const;
  // Reads on until the first message of `topic` (or the end) to learn the file's schemas,
  // channels and attachments, then starts again from the top.
  void scan_header_records(const std::string& topic);

  bool complete() const noexcept { return complete_; }
  const std::string& damage() const noexcept { return damage_; }
  std::uint64_t offset() const noexcept { return file_pos_; }
  std::uint64_t chunks_read() const noexcept { return chunks_; }

 private:
  bool read_bytes(void* dst, std::size_t n) noexcept;
  bool next_record(std::uint8_t* op, const std::uint8_t** body, std::uint64_t* len) noexcept;
  bool handle_top(std::uint8_t op, const std::uint8_t* body, std::uint64_t len) noexcept;
  bool open_chunk(const std::uint8_t* body, std::uint64_t len) noexcept;
  bool take_definition(std::uint8_t op, const std::uint8_t* body, std::uint64_t len) noexcept;
  bool set_damage(std::uint64_t at, const char* why) noexcept;
  void rewind();

  std::string path_;
  std::FILE* file_ = nullptr;
  std::vector<std::uint8_t> memory_;  // the fuzz target's bytes
  std::size_t memory_pos_ = 0;
  std::uint64_t file_pos_ = 0, file_size_ = 0;
  std::uint64_t record_at_ = 0;
  std::vector<std::uint8_t> record_;  // the current top-level record's content
  std::vector<std::uint8_t> chunk_;   // the current chunk's records, decompressed
  std::size_t chunk_pos_ = 0, chunk_size_ = 0;
  std::uint64_t chunk_at_ = 0;
  bool in_chunk_ = false, ended_ = false, complete_ = false;
  std::string damage_;
  void* zstd_ = nullptr;
  std::uint64_t chunks_ = 0;
  std::vector<SchemaInfo> schemas_;
  std::vector<ChannelInfo> channels_;
  std::vector<AttachmentInfo> attachments_;
  std::vector<MetadataInfo> metadata_;
};

}  // namespace echosight::mcap
