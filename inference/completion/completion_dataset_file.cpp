#include "inference/completion/completion_dataset_file.h"

#include <zlib.h>

#include <algorithm>
#include <cmath>
#include <cstring>

namespace echosight::completion {

namespace {
constexpr std::size_t kHeaderBytes = 8 + 4 + 4 + 4 + 4 + 4 + 4 + 8 + 8;  // 48
}  // namespace

std::string CompletionWriter::open(const std::string& path, const CompletionHeader& h) {
  header_ = h;
  written_ = 0;
  if (std::string e = out_.open(path, kCompletionMagic, kCompletionVersion); !e.empty()) return e;
  out_.put_value(h.views);
  out_.put_value(h.height);
  out_.put_value(h.width);
  out_.put_value(h.camera_distance);
  out_.put_value(h.split);
  out_.put_value(h.seed);
  out_.put_value(h.sample_count);
  return out_.status();
}

std::string CompletionWriter::append(const CompletionSample& s) {
  if (!out_.is_open()) return out_.path() + ": not open";
  const std::size_t pixels =
      static_cast<std::size_t>(header_.views) * header_.height * header_.width;
  if (s.truth.data.size() != pixels * 3 || s.input.size() % 3 != 0)
    return out_.path() + ": record " + std::to_string(written_) +
           " does not match the header's sizes";
  std::vector<std::uint16_t> q(pixels * 3);
  for (std::size_t i = 0; i < q.size(); ++i)
    q[i] =
        static_cast<std::uint16_t>(std::lround(std::clamp(s.truth.data[i], 0.0f, 1.0f) * 65535.0f));
  uLongf packed_size = compressBound(static_cast<uLong>(q.size() * 2));
  std::vector<Bytef> packed(packed_size);
  if (compress2(packed.data(), &packed_size, reinterpret_cast<const Bytef*>(q.data()),
                static_cast<uLong>(q.size() * 2), 6) != Z_OK)
    return out_.path() + ": zlib failed on record " + std::to_string(written_);
  const std::uint32_t n = static_cast<std::uint32_t>(s.input_points());
  const std::uint32_t packed32 = static_cast<std::uint32_t>(packed_size);
  const std::uint8_t pad[3] = {0, 0, 0};
  out_.put(&s.object_id, 4);
  out_.put(&s.family, 1);
  out_.put(pad, 3);
  out_.put(&n, 4);
  out_.put(s.centre, 12);
  out_.put(&s.scale, 4);
  out_.put(s.input.data(), s.input.size() * 4);
  out_.put(&packed32, 4);
  out_.put(packed.data(), packed_size);
  ++written_;
  return out_.status();
}

std::string CompletionWriter::finish() {
  if (!out_.is_open()) return out_.path() + ": not open";
  if (written_ != header_.sample_count)
    return out_.path() + ": " + std::to_string(written_) + " records written, header says " +
           std::to_string(header_.sample_count);
  return out_.finish();
}

CompletionRead read_completion_dataset(const std::string& path) {
  CompletionRead r;
  std::vector<unsigned char> buf;
  r.error = read_file_bytes(path, &buf);
  if (r.error.empty())
    r.error = check_magic_and_version(buf, path, kCompletionMagic, kCompletionVersion, kHeaderBytes,
                                      "completion dataset");
  if (r.error.empty() && !crc_matches(buf))
    r.error = path + ": checksum mismatch (corrupt or truncated file)";
  if (!r.error.empty()) return r;
  CompletionHeader& h = r.header;
  h.views = load_le<std::uint32_t>(&buf[12]);
  h.height = load_le<std::uint32_t>(&buf[16]);
  h.width = load_le<std::uint32_t>(&buf[20]);
  h.camera_distance = load_le<float>(&buf[24]);
  h.split = load_le<std::uint32_t>(&buf[28]);
  h.seed = load_le<std::uint64_t>(&buf[32]);
  h.sample_count = load_le<std::uint64_t>(&buf[40]);
  if (h.views != static_cast<std::uint32_t>(ViewRig::kViews) || h.height == 0 || h.width == 0 ||
      h.height > 4096 || h.width > 4096 || !(h.camera_distance > 1.0f)) {
    r.error = path + ": header: unsupported views " + std::to_string(h.views) + ", size " +
              std::to_string(h.height) + "x" + std::to_string(h.width) + " or camera distance";
    return r;
  }
  const std::size_t pixels = static_cast<std::size_t>(h.views) * h.height * h.width;
  const std::size_t end = buf.size() - 4;
  std::size_t at = kHeaderBytes;
  // Sized at the first record whose compressed views could fill it: a header's size alone
  // (up to 4 x 4096 x 4096 x 3 x 2 bytes) must not buy an allocation.
  std::vector<std::uint16_t> q;
  const std::size_t view_bytes = pixels * 3 * 2;
  for (std::uint64_t k = 0; k < h.sample_count; ++k) {
    const std::string where = path + ": record " + std::to_string(k) + ": ";
    if (end - at < 28) {
      r.error = where + "truncated";
      return r;
    }
    CompletionSample s;
    s.object_id = load_le<std::uint32_t>(&buf[at]);
    s.family = buf[at + 4];
    const auto n = load_le<std::uint32_t>(&buf[at + 8]);
    for (int a = 0; a < 3; ++a) s.centre[a] = load_le<float>(&buf[at + 12 + 4 * a]);
    s.scale = load_le<float>(&buf[at + 24]);
    at += 28;
    if ((end - at) / 12 < n) {
      r.error = where + "truncated in its " + std::to_string(n) + " input points";
      return r;
    }
    s.input.resize(static_cast<std::size_t>(n) * 3);
    std::memcpy(s.input.data(), &buf[at], s.input.size() * 4);
    at += s.input.size() * 4;
    for (float x : s.input)
      if (!std::isfinite(x)) {
        r.error = where + "non-finite input coordinate";
        return r;
      }
    if (end - at < 4) {
      r.error = where + "truncated before its views";
      return r;
    }
    const auto packed = load_le<std::uint32_t>(&buf[at]);
    at += 4;
    if (end - at < packed) {
      r.error = where + "truncated in its views";
      return r;
    }
    // Deflate cannot beat 1032:1 (RFC 1951: a 258-byte match in at most 2 bits, plus the
    // stream's own bytes): fewer compressed bytes than that cannot hold the views.
    constexpr std::size_t kMaxDeflateRatio = 1032;
    if (view_bytes > kMaxDeflateRatio * std::size_t{packed} + 64) {
      r.error = where + "views of " + std::to_string(view_bytes) + " bytes cannot come from " +
                std::to_string(packed) + " compressed bytes";
      return r;
    }
    if (q.empty()) q.resize(pixels * 3);
    uLongf out_size = static_cast<uLongf>(q.size() * 2);
    if (uncompress(reinterpret_cast<Bytef*>(q.data()), &out_size, &buf[at], packed) != Z_OK ||
        out_size != q.size() * 2) {
      r.error = where + "views do not inflate to " + std::to_string(q.size() * 2) + " bytes";
      return r;
    }
    at += packed;
    s.truth = MultiView(static_cast<int>(h.height), static_cast<int>(h.width));
    for (std::size_t i = 0; i < q.size(); ++i)
      s.truth.data[i] = static_cast<float>(q[i]) * (1.0f / 65535.0f);
    r.samples.push_back(std::move(s));
  }
  if (at != end) {
    r.error = path + ": " + std::to_string(end - at) + " trailing bytes after the records";
    r.samples.clear();
  }
  return r;
}

}  // namespace echosight::completion
