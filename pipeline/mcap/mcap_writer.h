#pragma once
// McapWriter: an MCAP file written as it is recorded, for readers that must survive a crash.
//
// Layout: magic, Header, then in the data section the Schemas, Channels, Attachments and
// Metadata given before recording, then one Chunk (zstd-compressed or plain) after another,
// each followed by its MessageIndex records; close() adds DataEnd, the summary section
// (Schemas, Channels, Statistics, ChunkIndexes, Attachment and Metadata indexes, with a
// SummaryOffset per group and the summary CRC) and the Footer. A file cut short (kill -9,
// power loss) is therefore readable by any streaming MCAP reader up to its last complete chunk:
// the recorder closes a chunk at least every flush period, and with `sync` each chunk is on the
// disk (fdatasync) before the next one starts.
//
// Contract
// - Constructed on the main thread: opens the file and allocates every buffer (the chunk, its
//   compressed form, the per-chunk message index, the chunk index for the summary); throws
//   std::runtime_error naming the path when it cannot open it. add_schema / add_channel /
//   add_attachment / add_metadata on the main thread before messages.
// - begin_message / end_message / flush_chunk on one thread (the recorder's): no allocation,
//   no locks, no exceptions. An I/O error (disk full, a removed USB disk) is kept in error()
//   and stops the file: later calls return false; what was written stays readable.
// - close() on the main thread after the last message; allocates the summary.
#include <cstdint>
#include <memory>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "pipeline/mcap/byte_writer.h"

namespace echosight::mcap {

struct McapWriterOptions {
  std::string compression = "zstd";    // "zstd" or "" (chunks stored uncompressed)
  int zstd_level = 1;                  // 1: fastest; the recorder's CPU share matters most
  std::size_t chunk_bytes = 4u << 20;  // a chunk's records before compression
  std::size_t max_chunks = 1u << 16;   // chunk index entries kept for the summary
  bool sync = true;                    // fdatasync each chunk (power-cut safety)
  std::string profile = "ros2";
  std::string library = "echosight";
};

class McapWriter {
 public:
  McapWriter(const std::string& path, const McapWriterOptions& options);
  ~McapWriter();
  McapWriter(const McapWriter&) = delete;
  McapWriter& operator=(const McapWriter&) = delete;

  // --- main thread, before messages ---
  std::uint16_t add_schema(std::string_view name, std::string_view encoding, std::string_view data);
  std::uint16_t add_channel(std::uint16_t schema_id, std::string_view topic,
                            std::string_view message_encoding,
                            const std::vector<std::pair<std::string, std::string>>& metadata = {});
  void add_attachment(std::string_view name, std::string_view media_type, std::string_view data,
                      std::uint64_t log_time_ns);
  void add_metadata(std::string_view name,
                    const std::vector<std::pair<std::string, std::string>>& entries);

  // --- the recording thread ---
  // Opens a message of up to max_body bytes in the current chunk (closing the chunk first when
  // it lacks the room) and returns a writer for its body; nullptr when the file has failed or
  // the message could never fit a chunk (counted by the caller).
  ByteWriter* begin_message(std::uint16_t channel, std::uint32_t sequence,
                            std::uint64_t log_time_ns, std::uint64_t publish_time_ns,
                            std::size_t max_body) noexcept;
  // Seals the message begun last; false (and the message left out) when its body overflowed.
  bool end_message() noexcept;
  // Compresses and writes the open chunk (nothing when it is empty). False on an I/O error.
  bool flush_chunk() noexcept;
  bool chunk_empty() const noexcept { return entries_ == 0; }
  std::size_t chunk_size() const noexcept { return chunk_.size(); }
  std::size_t chunk_capacity() const noexcept { return options_.chunk_bytes; }

  // --- main thread, once, after the last message ---
  // Flushes, writes the summary and footer, syncs and closes. False on an I/O error.
  bool close();

  // Any thread (relaxed figures for summary.json).
  bool failed() const noexcept { return failed_; }
  const char* error() const noexcept { return error_; }
  std::uint64_t messages() const noexcept { return message_count_; }
  std::uint64_t chunks() const noexcept { return chunk_count_; }
  std::uint64_t bytes() const noexcept { return offset_; }

 private:
  bool write_all(const void* a, std::size_t na, const void* b = nullptr, std::size_t nb = 0,
                 const void* c = nullptr, std::size_t nc = 0) noexcept;
  void fail(const char* what, int err) noexcept;
  void write_record_now(std::vector<std::uint8_t>& rec);

  struct IndexEntry {
    std::uint64_t log_time;
    std::uint64_t offset;  // within the chunk's uncompressed records
    std::uint16_t channel;
  };
  struct ChunkIndexEntry {
    std::uint64_t start_time, end_time, chunk_offset, chunk_length, index_length;
    std::uint64_t compressed_size, uncompressed_size;
    std::uint64_t index_offsets[16];  // per channel id, 0 = none
  };
  static constexpr int kMaxChannels = 16;

  std::string path_;
  McapWriterOptions options_;
  int fd_ = -1;
  std::uint64_t offset_ = 0;
  bool failed_ = false, closed_ = false;
  char error_[256] = "";

  std::unique_ptr<std::uint8_t[]> chunk_buf_, packed_, index_buf_;
  std::size_t packed_capacity_ = 0, index_capacity_ = 0;
  ByteWriter chunk_{nullptr, 0};
  ByteWriter body_{nullptr, 0};
  std::size_t message_start_ = 0;  // chunk offset of the open message's record
  std::uint16_t open_channel_ = 0;
  std::uint64_t open_log_time_ = 0;
  std::unique_ptr<IndexEntry[]> index_;
  std::size_t index_max_ = 0, entries_ = 0;
  std::uint64_t chunk_start_time_ = 0, chunk_end_time_ = 0;
  std::unique_ptr<std::uint8_t[]> zstd_workspace_;
  void* zstd_ctx_ = nullptr;
  std::unique_ptr<ChunkIndexEntry[]> chunk_index_;
  std::size_t chunk_count_ = 0;
  bool chunk_index_full_ = false;

  // What the summary repeats (main thread).
  std::vector<std::vector<std::uint8_t>> schema_records_, channel_records_;
  struct AttachmentIndexEntry {
    std::uint64_t offset, length, log_time, data_size;
    std::string name, media_type;
  };
  std::vector<AttachmentIndexEntry> attachments_;
  struct MetadataIndexEntry {
    std::uint64_t offset, length;
    std::string name;
  };
  std::vector<MetadataIndexEntry> metadata_;
  int n_channels_ = 0, n_schemas_ = 0;
  std::uint64_t message_count_ = 0, first_time_ = UINT64_MAX, last_time_ = 0;
  std::uint64_t channel_counts_[kMaxChannels] = {};
};

}  // namespace echosight::mcap
