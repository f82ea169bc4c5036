#include "pipeline/mcap/mcap_reader.h"

// The static-context calls (a compression workspace allocated once, at open) are in zstd.h's
// "experimental" section; Debian's libzstd.so exports them.
#ifndef ZSTD_STATIC_LINKING_ONLY
#define ZSTD_STATIC_LINKING_ONLY
#endif
#include <zstd.h>

#include <cerrno>
#include <cstring>
#include <stdexcept>

#include "pipeline/mcap/crc32.h"
#include "pipeline/mcap/mcap_format.h"

namespace echosight::mcap {

namespace {

// A bounds-checked little-endian cursor over one record's content.
struct Cursor {
  const std::uint8_t* p;
  std::size_t n, i = 0;
  bool ok = true;
  bool need(std::size_t k) {
    if (!ok || n - i < k) ok = false;
    return ok;
  }
  std::uint64_t le(int bytes) {
    if (!need(static_cast<std::size_t>(bytes))) return 0;
    std::uint64_t v = 0;
    for (int b = 0; b < bytes; ++b) v |= static_cast<std::uint64_t>(p[i + b]) << (8 * b);
    i += static_cast<std::size_t>(bytes);
    return v;
  }
  std::uint16_t u16() { return static_cast<std::uint16_t>(le(2)); }
  std::uint32_t u32() { return static_cast<std::uint32_t>(le(4)); }
  std::uint64_t u64() { return le(8); }
  std::string str() { return blob(u32()); }
  std::string blob(std::uint64_t len) {
    if (!ok || len > n - i) {
      ok = false;
      return {};
    }
    std::string s(reinterpret_cast<const char*>(p + i), static_cast<std::size_t>(len));
    i += static_cast<std::size_t>(len);
    return s;
  }
};

// Anything larger is a damaged length field, not a record (a chunk is a few MiB).
constexpr std::uint64_t kMaxRecordBytes = 1ull << 31;
// A chunk's records, decompressed: at most record.chunk_mib's ceiling. A length beyond it is
// damage, refused before anything is allocated for it.
constexpr std::uint64_t kMaxChunkBytes = 256ull << 20;

}  // namespace

McapReader::McapReader(const std::string& path) : path_(path) {
  file_ = std::fopen(path.c_str(), "rb");
  if (file_ == nullptr)
    throw std::runtime_error("cannot open recording " + path + ": " + std::strerror(errno));
  if (std::fseek(file_, 0, SEEK_END) == 0) {
    const long end = std::ftell(file_);
    file_size_ = end > 0 ? static_cast<std::uint64_t>(end) : 0;
  }
  rewind();
  if (!damage_.empty()) throw std::runtime_error(damage_);
}

McapReader::McapReader(const std::uint8_t* data, std::size_t size)
    : path_("(memory)"), memory_(data, data + size), file_size_(size) {
  rewind();
}

McapReader::~McapReader() {
  if (file_) std::fclose(file_);
  if (zstd_) ZSTD_freeDCtx(static_cast<ZSTD_DCtx*>(zstd_));
}

void McapReader::rewind() {
  if (file_) std::fseek(file_, 0, SEEK_SET);
  memory_pos_ = 0;
  file_pos_ = 0;
  in_chunk_ = ended_ = complete_ = false;
  damage_.clear();
  std::uint8_t magic[8];
  if (!read_bytes(magic, 8) || std::memcmp(magic, kMagic, 8) != 0)
    set_damage(0, "not an MCAP file (no MCAP0 magic)");
}

bool McapReader::read_bytes(void* dst, std::size_t n) noexcept {
  if (file_) {
    const std::size_t got = std::fread(dst, 1, n, file_);
    file_pos_ += got;
    return got == n;
  }
  const std::size_t got = std::min(n, memory_.size() - memory_pos_);
  if (got > 0) std::memcpy(dst, memory_.data() + memory_pos_, got);  // an empty input has no data()
  memory_pos_ += got;
  file_pos_ += got;
  return got == n;
}

bool McapReader::set_damage(std::uint64_t at, const char* why) noexcept {
  if (damage_.empty()) {
    char buf[384];
    std::snprintf(buf, sizeof buf, "%s: byte %llu: %s", path_.c_str(),
                  static_cast<unsigned long long>(at), why);
    damage_ = buf;
  }
  ended_ = true;
  return false;
}

bool McapReader::next_record(std::uint8_t* op, const std::uint8_t** body,
                             std::uint64_t* len) noexcept {
  if (ended_) return false;
  record_at_ = file_pos_;
  std::uint8_t prefix[kRecordPrefixBytes];
  const std::uint64_t before = file_pos_;
  if (!read_bytes(prefix, sizeof prefix)) {
    return set_damage(before, file_pos_ == before ? "truncated: the file ends without its footer"
                                                  : "truncated: a record's header is cut short");
  }
  *op = prefix[0];
  std::uint64_t n = 0;
  for (int b = 0; b < 8; ++b) n |= static_cast<std::uint64_t>(prefix[1 + b]) << (8 * b);
  if (n > kMaxRecordBytes) return set_damage(before, "record length is implausible (> 2 GiB)");
  // Nothing is allocated for a record the file cannot hold.
  if (n > file_size_ - std::min(file_size_, file_pos_))
    return set_damage(before, "truncated: a record is cut short (the file ends inside it)");
  try {
    if (record_.size() < n) record_.resize(static_cast<std::size_t>(n));
  } catch (const std::bad_alloc&) {
    return set_damage(before, "record too large for memory");
  }
  if (!read_bytes(record_.data(), static_cast<std::size_t>(n)))
    return set_damage(before, "truncated: a record is cut short (the file ends inside it)");
  *body = record_.data();
  *len = n;
  return true;
}

bool McapReader::take_definition(std::uint8_t op, const std::uint8_t* body,
                                 std::uint64_t len) noexcept {
  Cursor c{body, static_cast<std::size_t>(len)};
  try {
    if (op == static_cast<std::uint8_t>(Op::kSchema)) {
      SchemaInfo s;
      s.id = c.u16();
      s.name = c.str();
      s.encoding = c.str();
      s.data = c.blob(c.u32());
      if (!c.ok) return false;
      for (const SchemaInfo& k : schemas_)
        if (k.id == s.id) return true;
      schemas_.push_back(std::move(s));
    } else {
      ChannelInfo ch;
      ch.id = c.u16();
      ch.schema_id = c.u16();
      ch.topic = c.str();
      ch.message_encoding = c.str();
      if (!c.ok) return false;
      for (const ChannelInfo& k : channels_)
        if (k.id == ch.id) return true;
      channels_.push_back(std::move(ch));
    }
  } catch (const std::bad_alloc&) {
    return false;
  }
  return true;
}

bool McapReader::open_chunk(const std::uint8_t* body, std::uint64_t len) noexcept {
  Cursor c{body, static_cast<std::size_t>(len)};
  c.u64();  // message start time
  c.u64();  // message end time
  const std::uint64_t usize = c.u64();
  const std::uint32_t crc = c.u32();
  const std::uint32_t clen = c.u32();
  if (!c.need(clen)) return set_damage(record_at_, "chunk header cut short");
  const std::string compression(reinterpret_cast<const char*>(c.p + c.i), clen);
  c.i += clen;
  const std::uint64_t rsize = c.u64();
  if (!c.ok || rsize > c.n - c.i) return set_damage(record_at_, "chunk records run past the chunk");
  if (usize > kMaxChunkBytes)
    return set_damage(record_at_, "chunk size is implausible (> 256 MiB decompressed)");
  try {
    if (chunk_.size() < usize) chunk_.resize(static_cast<std::size_t>(usize));
  } catch (const std::bad_alloc&) {
    return set_damage(record_at_, "chunk too large for memory");
  }
  const std::uint8_t* records = c.p + c.i;
  if (compression.empty()) {
    if (rsize != usize) return set_damage(record_at_, "plain chunk's sizes disagree");
    if (rsize > 0) std::memcpy(chunk_.data(), records, static_cast<std::size_t>(rsize));
  } else if (compression == "zstd") {
    if (zstd_ == nullptr) zstd_ = ZSTD_createDCtx();
    const std::size_t got = ZSTD_decompressDCtx(static_cast<ZSTD_DCtx*>(zstd_), chunk_.data(),
                                                static_cast<std::size_t>(usize), records,
                                                static_cast<std::size_t>(rsize));
    if (ZSTD_isError(got) || got != usize)
      return set_damage(record_at_, "zstd chunk does not decompress to its stated size");
  } else {
    return set_damage(record_at_, "chunk compression is neither zstd nor none");
  }
  if (crc != 0 && crc32(chunk_.data(), static_cast<std::size_t>(usize)) != crc)
    return set_damage(record_at_, "chunk CRC mismatch (its records are corrupt)");
  chunk_at_ = record_at_;
  chunk_pos_ = 0;
  chunk_size_ = static_cast<std::size_t>(usize);
  in_chunk_ = true;
  ++chunks_;
  return true;
}

bool McapReader::next(MessageView* m) noexcept {
  for (;;) {
    if (in_chunk_) {
      if (chunk_pos_ == chunk_size_) {
        in_chunk_ = false;
        continue;
      }
      Cursor c{chunk_.data() + chunk_pos_, chunk_size_ - chunk_pos_};
      const auto op = static_cast<std::uint8_t>(c.le(1));
      const std::uint64_t len = c.u64();
      if (!c.ok || len > c.n - c.i)
        return set_damage(chunk_at_, "a record inside the chunk runs past the chunk's end");
      const std::uint8_t* body = c.p + c.i;
      chunk_pos_ += c.i + static_cast<std::size_t>(len);
      if (op == static_cast<std::uint8_t>(Op::kMessage)) {
        Cursor b{body, static_cast<std::size_t>(len)};
        m->channel = b.u16();
        m->sequence = b.u32();
        m->log_time = b.u64();
        m->publish_time = b.u64();
        if (!b.ok) return set_damage(chunk_at_, "a message inside the chunk is cut short");
        m->data = body + b.i;
        m->size = b.n - b.i;
        return true;
      }
      if ((op == static_cast<std::uint8_t>(Op::kSchema) ||
           op == static_cast<std::uint8_t>(Op::kChannel)) &&
          !take_definition(op, body, len))
        return set_damage(chunk_at_, "a schema or channel inside the chunk is malformed");
      continue;
    }
    std::uint8_t op = 0;
    const std::uint8_t* body = nullptr;
    std::uint64_t len = 0;
    if (!next_record(&op, &body, &len)) return false;
    switch (static_cast<Op>(op)) {
      case Op::kChunk:
        if (!open_chunk(body, len)) return false;
        break;
      case Op::kMessage: {
        Cursor b{body, static_cast<std::size_t>(len)};
        m->channel = b.u16();
        m->sequence = b.u32();
        m->log_time = b.u64();
        m->publish_time = b.u64();
        if (!b.ok) return set_damage(record_at_, "message record cut short");
        m->data = body + b.i;
        m->size = b.n - b.i;
        return true;
      }
      case Op::kSchema:
      case Op::kChannel:
        if (!take_definition(op, body, len))
          return set_damage(record_at_, "malformed schema or channel record");
        break;
      case Op::kAttachment: {
        Cursor b{body, static_cast<std::size_t>(len)};
        AttachmentInfo a;
        try {
          a.log_time = b.u64();
          b.u64();
          a.name = b.str();
          a.media_type = b.str();
          a.data = b.blob(b.u64());
          if (!b.ok) return set_damage(record_at_, "malformed attachment record");
          bool seen = false;
          for (const AttachmentInfo& k : attachments_) seen = seen || k.name == a.name;
          if (!seen) attachments_.push_back(std::move(a));
        } catch (const std::bad_alloc&) {
          return set_damage(record_at_, "attachment too large for memory");
        }
        break;
      }
      case Op::kMetadata: {
        Cursor b{body, static_cast<std::size_t>(len)};
        try {
          MetadataInfo md;
          md.name = b.str();
          const std::uint32_t bytes = b.u32();
          const std::size_t end = b.i + bytes;
          if (!b.ok || end > b.n) return set_damage(record_at_, "malformed metadata record");
          while (b.ok && b.i < end) {
            std::string k = b.str();
            std::string v = b.str();
            md.entries.emplace_back(std::move(k), std::move(v));
          }
          if (!b.ok) return set_damage(record_at_, "malformed metadata record");
          bool seen = false;
          for (const MetadataInfo& k : metadata_) seen = seen || k.name == md.name;
          if (!seen) metadata_.push_back(std::move(md));
        } catch (const std::bad_alloc&) {
          return set_damage(record_at_, "metadata too large for memory");
        }
        break;
      }
      case Op::kFooter: {
        std::uint8_t magic[8];
        if (!read_bytes(magic, 8) || std::memcmp(magic, kMagic, 8) != 0)
          return set_damage(file_pos_, "footer not followed by the closing magic");
        complete_ = true;
        ended_ = true;
        return false;
      }
      default:
        break;  // index, statistics, summary records: not needed to replay
    }
  }
}

const ChannelInfo* McapReader::channel(const std::string& topic) const {
  for (const ChannelInfo& c : channels_)
    if (c.topic == topic) return &c;
  return nullptr;
}

void McapReader::scan_header_records(const std::string& topic) {
  MessageView m;
  while (next(&m)) {
    const ChannelInfo* c = channel(topic);
    if (c && m.channel == c->id) break;
  }
  rewind();  // damage found here is met again by the reads that follow
}

}  // namespace echosight::mcap
