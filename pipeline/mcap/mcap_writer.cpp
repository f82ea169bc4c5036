#include "pipeline/mcap/mcap_writer.h"

#include <fcntl.h>
#include <sys/uio.h>
#include <unistd.h>
// The static-context calls (a compression workspace allocated once, at open) are in zstd.h's
// "experimental" section; Debian's libzstd.so exports them.
#ifndef ZSTD_STATIC_LINKING_ONLY
#define ZSTD_STATIC_LINKING_ONLY
#endif
#include <zstd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <stdexcept>

#include "pipeline/mcap/crc32.h"
#include "pipeline/mcap/mcap_format.h"

namespace echosight::mcap {

namespace {

// A record built on the main thread: opcode, length placeholder, content via fill(w).
template <class Fill>
std::vector<std::uint8_t> build_record(Op op, std::size_t content_bound, Fill&& fill) {
  std::vector<std::uint8_t> rec(kRecordPrefixBytes + content_bound);
  ByteWriter w(rec.data(), rec.size());
  w.u8(static_cast<std::uint8_t>(op));
  w.u64(0);
  fill(w);
  if (w.overflow()) throw std::logic_error("mcap: record larger than its bound");
  w.patch_u64(1, w.size() - kRecordPrefixBytes);
  rec.resize(w.size());
  return rec;
}

std::size_t map_bound(const std::vector<std::pair<std::string, std::string>>& m) {
  std::size_t n = 4;
  for (const auto& [k, v] : m) n += 8 + k.size() + v.size();
  return n;
}

void write_map(ByteWriter& w, const std::vector<std::pair<std::string, std::string>>& m) {
  const std::size_t at = w.size();
  w.u32(0);
  for (const auto& [k, v] : m) {
    w.str(k);
    w.str(v);
  }
  w.patch_u32(at, static_cast<std::uint32_t>(w.size() - at - 4));
}

}  // namespace

McapWriter::McapWriter(const std::string& path, const McapWriterOptions& options)
    : path_(path), options_(options) {
  if (options_.compression != "zstd" && !options_.compression.empty())
    throw std::runtime_error("mcap: compression \"" + options_.compression +
                             "\" is not one of \"zstd\", \"\"");
  if (options_.chunk_bytes < 4096) options_.chunk_bytes = 4096;
  fd_ = ::open(path.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd_ < 0)
    throw std::runtime_error("cannot create recording " + path + ": " + std::strerror(errno));
  chunk_buf_.reset(new std::uint8_t[options_.chunk_bytes]);
  chunk_ = ByteWriter(chunk_buf_.get(), options_.chunk_bytes);
  // The smallest message record is prefix + fixed part: the index can never overflow.
  index_max_ = options_.chunk_bytes / (kRecordPrefixBytes + kMessageFixedBytes) + 1;
  index_.reset(new IndexEntry[index_max_]);
  index_capacity_ = kMaxChannels * (kRecordPrefixBytes + 6) + index_max_ * 16;
  index_buf_.reset(new std::uint8_t[index_capacity_]);
  if (options_.compression == "zstd") {
    const std::size_t ws = ZSTD_estimateCCtxSize(options_.zstd_level);
    zstd_workspace_.reset(new std::uint8_t[ws]);
    zstd_ctx_ = ZSTD_initStaticCCtx(zstd_workspace_.get(), ws);
    if (zstd_ctx_ == nullptr) throw std::runtime_error("mcap: zstd context");
    packed_capacity_ = ZSTD_compressBound(options_.chunk_bytes);
    packed_.reset(new std::uint8_t[packed_capacity_]);
  }
  chunk_index_.reset(new ChunkIndexEntry[options_.max_chunks ? options_.max_chunks : 1]);

  std::vector<std::uint8_t> head(kMagic, kMagic + 8);
  if (!write_all(head.data(), head.size())) throw std::runtime_error(error_);
  auto header = build_record(Op::kHeader, 8 + options_.profile.size() + options_.library.size(),
                             [&](ByteWriter& w) {
                               w.str(options_.profile);
                               w.str(options_.library);
                             });
  write_record_now(header);
}

McapWriter::~McapWriter() {
  if (fd_ >= 0) ::close(fd_);
}

void McapWriter::fail(const char* what, int err) noexcept {
  if (!failed_)
    std::snprintf(error_, sizeof error_, "recording %s: %s: %s", path_.c_str(), what,
                  std::strerror(err));
  failed_ = true;
}

bool McapWriter::write_all(const void* a, std::size_t na, const void* b, std::size_t nb,
                           const void* c, std::size_t nc) noexcept {
  if (failed_) return false;
  iovec iov[3] = {
      {const_cast<void*>(a), na}, {const_cast<void*>(b), nb}, {const_cast<void*>(c), nc}};
  int first = 0;
  const int count = c ? 3 : (b ? 2 : 1);
  while (first < count) {
    const ssize_t n = ::writev(fd_, iov + first, count - first);
    if (n < 0) {
      if (errno == EINTR) continue;
      fail("write", errno);
      return false;
    }
    offset_ += static_cast<std::uint64_t>(n);
    std::size_t left = static_cast<std::size_t>(n);
    while (first < count && left >= iov[first].iov_len) left -= iov[first++].iov_len;
    if (first < count) {
      iov[first].iov_base = static_cast<std::uint8_t*>(iov[first].iov_base) + left;
      iov[first].iov_len -= left;
    }
  }
  return true;
}

void McapWriter::write_record_now(std::vector<std::uint8_t>& rec) {
  if (!write_all(rec.data(), rec.size())) throw std::runtime_error(error_);
}

std::uint16_t McapWriter::add_schema(std::string_view name, std::string_view encoding,
                                     std::string_view data) {
  const auto id = static_cast<std::uint16_t>(++n_schemas_);
  auto rec = build_record(Op::kSchema, 14 + name.size() + encoding.size() + data.size(),
                          [&](ByteWriter& w) {
                            w.u16(id);
                            w.str(name);
                            w.str(encoding);
                            w.u32(static_cast<std::uint32_t>(data.size()));
                            w.raw(data.data(), data.size());
                          });
  write_record_now(rec);
  schema_records_.push_back(std::move(rec));
  return id;
}

std::uint16_t McapWriter::add_channel(
    std::uint16_t schema_id, std::string_view topic, std::string_view message_encoding,
    const std::vector<std::pair<std::string, std::string>>& metadata) {
  if (n_channels_ >= kMaxChannels) throw std::logic_error("mcap: too many channels");
  const auto id = static_cast<std::uint16_t>(n_channels_++);
  auto rec =
      build_record(Op::kChannel, 12 + topic.size() + message_encoding.size() + map_bound(metadata),
                   [&](ByteWriter& w) {
                     w.u16(id);
                     w.u16(schema_id);
                     w.str(topic);
                     w.str(message_encoding);
                     write_map(w, metadata);
                   });
  write_record_now(rec);
  channel_records_.push_back(std::move(rec));
  return id;
}

void McapWriter::add_attachment(std::string_view name, std::string_view media_type,
                                std::string_view data, std::uint64_t log_time_ns) {
  const std::uint64_t at = offset_;
  auto rec = build_record(
      Op::kAttachment, 40 + name.size() + media_type.size() + data.size(), [&](ByteWriter& w) {
        w.u64(log_time_ns);
        w.u64(log_time_ns);  // create_time
        w.str(name);
        w.str(media_type);
        w.u64(data.size());
        w.raw(data.data(), data.size());
        // The CRC covers everything from log_time to the data's end.
        w.u32(crc32(w.data() + kRecordPrefixBytes, w.size() - kRecordPrefixBytes));
      });
  write_record_now(rec);
  attachments_.push_back(
      {at, rec.size(), log_time_ns, data.size(), std::string(name), std::string(media_type)});
}

void McapWriter::add_metadata(std::string_view name,
                              const std::vector<std::pair<std::string, std::string>>& entries) {
  const std::uint64_t at = offset_;
  auto rec = build_record(Op::kMetadata, 4 + name.size() + map_bound(entries), [&](ByteWriter& w) {
    w.str(name);
    write_map(w, entries);
  });
  write_record_now(rec);
  metadata_.push_back({at, rec.size(), std::string(name)});
}

ByteWriter* McapWriter::begin_message(std::uint16_t channel, std::uint32_t sequence,
                                      std::uint64_t log_time_ns, std::uint64_t publish_time_ns,
                                      std::size_t max_body) noexcept {
  if (failed_ || channel >= n_channels_) return nullptr;
  const std::size_t need = kRecordPrefixBytes + kMessageFixedBytes + max_body;
  if (need > options_.chunk_bytes) return nullptr;
  if (options_.chunk_bytes - chunk_.size() < need && !flush_chunk()) return nullptr;
  message_start_ = chunk_.size();
  chunk_.u8(static_cast<std::uint8_t>(Op::kMessage));
  chunk_.u64(0);
  chunk_.u16(channel);
  chunk_.u32(sequence);
  chunk_.u64(log_time_ns);
  chunk_.u64(publish_time_ns);
  open_channel_ = channel;
  open_log_time_ = log_time_ns;
  body_ = ByteWriter(chunk_buf_.get() + chunk_.size(), options_.chunk_bytes - chunk_.size());
  return &body_;
}

bool McapWriter::end_message() noexcept {
  if (body_.overflow() || failed_) {
    chunk_.rewind(message_start_);
    return false;
  }
  (void)chunk_.reserve(body_.size());
  chunk_.patch_u64(message_start_ + 1, chunk_.size() - message_start_ - kRecordPrefixBytes);
  index_[entries_++] = {open_log_time_, message_start_, open_channel_};
  if (entries_ == 1 || open_log_time_ < chunk_start_time_) chunk_start_time_ = open_log_time_;
  if (entries_ == 1 || open_log_time_ > chunk_end_time_) chunk_end_time_ = open_log_time_;
  ++message_count_;
  ++channel_counts_[open_channel_];
  if (open_log_time_ < first_time_) first_time_ = open_log_time_;
  if (open_log_time_ > last_time_) last_time_ = open_log_time_;
  return true;
}

bool McapWriter::flush_chunk() noexcept {
  if (failed_) return false;
  if (entries_ == 0) return true;
  const std::uint8_t* records = chunk_buf_.get();
  std::size_t records_size = chunk_.size();
  const std::uint32_t crc = crc32(records, records_size);
  if (zstd_ctx_) {
    const std::size_t n =
        ZSTD_compressCCtx(static_cast<ZSTD_CCtx*>(zstd_ctx_), packed_.get(), packed_capacity_,
                          records, records_size, options_.zstd_level);
    if (ZSTD_isError(n)) {
      std::snprintf(error_, sizeof error_, "recording %s: zstd: %s", path_.c_str(),
                    ZSTD_getErrorName(n));
      failed_ = true;
      return false;
    }
    records = packed_.get();
    records_size = n;
  }
  const char* compression = zstd_ctx_ ? "zstd" : "";
  const std::size_t clen = std::strlen(compression);
  std::uint8_t head[64];
  ByteWriter h(head, sizeof head);
  h.u8(static_cast<std::uint8_t>(Op::kChunk));
  h.u64(8 + 8 + 8 + 4 + 4 + clen + 8 + records_size);
  h.u64(chunk_start_time_);
  h.u64(chunk_end_time_);
  h.u64(chunk_.size());
  h.u32(crc);
  h.str(compression);
  h.u64(records_size);
  const std::uint64_t chunk_offset = offset_;
  const std::uint64_t chunk_length = h.size() + records_size;

  // The message indexes, one per channel with messages in this chunk, after the chunk.
  ChunkIndexEntry ci{};
  ByteWriter ix(index_buf_.get(), index_capacity_);
  for (int c = 0; c < n_channels_; ++c) {
    const std::size_t at = ix.size();
    ix.u8(static_cast<std::uint8_t>(Op::kMessageIndex));
    ix.u64(0);
    ix.u16(static_cast<std::uint16_t>(c));
    ix.u32(0);
    std::uint32_t n = 0;
    for (std::size_t i = 0; i < entries_; ++i)
      if (index_[i].channel == c) {
        ix.u64(index_[i].log_time);
        ix.u64(index_[i].offset);
        ++n;
      }
    if (n == 0) {
      ix.rewind(at);
      continue;
    }
    ix.patch_u32(at + kRecordPrefixBytes + 2, n * 16);
    ix.patch_u64(at + 1, ix.size() - at - kRecordPrefixBytes);
    ci.index_offsets[c] = chunk_offset + chunk_length + at;
  }
  if (!write_all(head, h.size(), records, records_size, index_buf_.get(), ix.size())) return false;
  if (options_.sync && ::fdatasync(fd_) != 0 && errno != EINVAL) {
    fail("fdatasync", errno);
    return false;
  }
  if (chunk_count_ < options_.max_chunks) {
    ci.start_time = chunk_start_time_;
    ci.end_time = chunk_end_time_;
    ci.chunk_offset = chunk_offset;
    ci.chunk_length = chunk_length;
    ci.index_length = ix.size();
    ci.compressed_size = records_size;
    ci.uncompressed_size = chunk_.size();
    chunk_index_[chunk_count_] = ci;
  } else {
    chunk_index_full_ = true;
  }
  ++chunk_count_;
  chunk_.rewind(0);
  entries_ = 0;
  return true;
}

bool McapWriter::close() {
  if (closed_) return !failed_;
  closed_ = true;
  if (!flush_chunk()) {
    ::close(fd_);
    fd_ = -1;
    return false;
  }
  std::vector<std::uint8_t> tail;
  auto put = [&](const std::vector<std::uint8_t>& r) {
    tail.insert(tail.end(), r.begin(), r.end());
  };
  put(build_record(Op::kDataEnd, 4, [](ByteWriter& w) { w.u32(0); }));  // no data CRC
  const std::uint64_t summary_start = offset_ + tail.size();
  struct Group {
    Op op;
    std::uint64_t start, length;
  };
  std::vector<Group> groups;
  auto group = [&](Op op, auto&& body) {
    const std::uint64_t start = offset_ + tail.size();
    body();
    const std::uint64_t length = offset_ + tail.size() - start;
    if (length > 0) groups.push_back({op, start, length});
  };
  group(Op::kSchema, [&] {
    for (const auto& r : schema_records_) put(r);
  });
  group(Op::kChannel, [&] {
    for (const auto& r : channel_records_) put(r);
  });
  group(Op::kStatistics, [&] {
    put(build_record(Op::kStatistics, 64 + 10 * kMaxChannels, [&](ByteWriter& w) {
      w.u64(message_count_);
      w.u16(static_cast<std::uint16_t>(n_schemas_));
      w.u32(static_cast<std::uint32_t>(n_channels_));
      w.u32(static_cast<std::uint32_t>(attachments_.size()));
      w.u32(static_cast<std::uint32_t>(metadata_.size()));
      w.u32(static_cast<std::uint32_t>(chunk_count_));
      w.u64(message_count_ ? first_time_ : 0);
      w.u64(message_count_ ? last_time_ : 0);
      const std::size_t at = w.size();
      w.u32(0);
      for (int c = 0; c < n_channels_; ++c) {
        w.u16(static_cast<std::uint16_t>(c));
        w.u64(channel_counts_[c]);
      }
      w.patch_u32(at, static_cast<std::uint32_t>(w.size() - at - 4));
    }));
  });
  // A chunk index that overflowed max_chunks is left out whole: readers then scan the file
  // (an index of only the first chunks would hide the rest).
  if (!chunk_index_full_)
    group(Op::kChunkIndex, [&] {
      for (std::size_t i = 0; i < chunk_count_; ++i) {
        const ChunkIndexEntry& e = chunk_index_[i];
        put(build_record(Op::kChunkIndex, 96 + 10 * kMaxChannels, [&](ByteWriter& w) {
          w.u64(e.start_time);
          w.u64(e.end_time);
          w.u64(e.chunk_offset);
          w.u64(e.chunk_length);
          const std::size_t at = w.size();
          w.u32(0);
          for (int c = 0; c < n_channels_; ++c)
            if (e.index_offsets[c]) {
              w.u16(static_cast<std::uint16_t>(c));
              w.u64(e.index_offsets[c]);
            }
          w.patch_u32(at, static_cast<std::uint32_t>(w.size() - at - 4));
          w.u64(e.index_length);
          w.str(zstd_ctx_ ? "zstd" : "");
          w.u64(e.compressed_size);
          w.u64(e.uncompressed_size);
        }));
      }
    });
  group(Op::kAttachmentIndex, [&] {
    for (const auto& a : attachments_)
      put(build_record(Op::kAttachmentIndex, 56 + a.name.size() + a.media_type.size(),
                       [&](ByteWriter& w) {
                         w.u64(a.offset);
                         w.u64(a.length);
                         w.u64(a.log_time);
                         w.u64(a.log_time);
                         w.u64(a.data_size);
                         w.str(a.name);
                         w.str(a.media_type);
                       }));
  });
  group(Op::kMetadataIndex, [&] {
    for (const auto& m : metadata_)
      put(build_record(Op::kMetadataIndex, 24 + m.name.size(), [&](ByteWriter& w) {
        w.u64(m.offset);
        w.u64(m.length);
        w.str(m.name);
      }));
  });
  const std::uint64_t summary_offset_start = offset_ + tail.size();
  for (const Group& g : groups)
    put(build_record(Op::kSummaryOffset, 17, [&](ByteWriter& w) {
      w.u8(static_cast<std::uint8_t>(g.op));
      w.u64(g.start);
      w.u64(g.length);
    }));
  // Footer: the summary CRC covers the summary and summary-offset sections and the footer's
  // own fields before it.
  std::uint8_t footer[29];
  ByteWriter f(footer, sizeof footer);
  f.u8(static_cast<std::uint8_t>(Op::kFooter));
  f.u64(20);
  f.u64(summary_start);
  f.u64(summary_offset_start);
  const std::size_t summary_at = summary_start - offset_;
  std::uint32_t crc =
      crc32_update(crc32_init(), tail.data() + summary_at, tail.size() - summary_at);
  crc = crc32_final(crc32_update(crc, footer, f.size()));
  f.u32(crc);
  tail.insert(tail.end(), footer, footer + f.size());
  tail.insert(tail.end(), kMagic, kMagic + 8);
  const bool ok = write_all(tail.data(), tail.size()) && ::fsync(fd_) == 0;
  if (!ok && !failed_) fail("fsync", errno);
  ::close(fd_);
  fd_ = -1;
  return ok;
}

}  // namespace echosight::mcap
