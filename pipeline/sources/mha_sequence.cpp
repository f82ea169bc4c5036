#include "pipeline/sources/mha_sequence.h"

#include <zlib.h>

#include <algorithm>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstdarg>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <limits>
#include <stdexcept>

namespace echosight {

namespace detail {

struct MhaInflater {
  z_stream z{};
  bool initialised = false;
  std::size_t allocations = 0;
  std::unique_ptr<unsigned char[]> in;  // compressed input chunk, allocated at open
  std::size_t in_capacity = 0;
  ~MhaInflater() {
    if (initialised) inflateEnd(&z);
  }
};

void MhaInflaterDeleter::operator()(MhaInflater* p) const noexcept { delete p; }
void FileCloser::operator()(std::FILE* f) const noexcept {
  if (f) std::fclose(f);
}

}  // namespace detail

namespace {

constexpr std::size_t kMaxLineBytes = std::size_t{1} << 20;
constexpr std::uint64_t kMaxHeaderBytes = std::uint64_t{256} << 20;
constexpr long long kMaxSide = 1 << 16;
constexpr long long kMaxFrames = 10'000'000;
constexpr long long kMaxFramePixels = 1LL << 30;
constexpr std::size_t kInputChunk = 256 * 1024;
// Largest |timestamp| in seconds that still converts to int64 nanoseconds with margin.
constexpr double kMaxTimestampS = 1e9;
// deflate cannot expand more than ~1032:1; anything claiming more is not this data.
constexpr std::uint64_t kMaxInflateRatio = 1100;

std::string_view trim(std::string_view s) {
  const char* ws = " \t\r\n\v\f";
  const auto b = s.find_first_not_of(ws);
  if (b == std::string_view::npos) return {};
  const auto e = s.find_last_not_of(ws);
  return s.substr(b, e - b + 1);
}

bool parse_ll(std::string_view s, long long* out) {
  if (!s.empty() && s.front() == '+') s.remove_prefix(1);
  const auto r = std::from_chars(s.data(), s.data() + s.size(), *out);
  return r.ec == std::errc() && r.ptr == s.data() + s.size() && !s.empty();
}

bool parse_double(std::string_view s, double* out) {
  if (!s.empty() && s.front() == '+') s.remove_prefix(1);
  const auto r = std::from_chars(s.data(), s.data() + s.size(), *out);
  return r.ec == std::errc() && r.ptr == s.data() + s.size() && !s.empty();
}

// Calls f(token) for each whitespace-separated token; no allocation.
template <class F>
void for_each_token(std::string_view s, F&& f) {
  std::size_t i = 0;
  while (i < s.size()) {
    while (i < s.size() && (s[i] == ' ' || s[i] == '\t')) ++i;
    std::size_t j = i;
    while (j < s.size() && s[j] != ' ' && s[j] != '\t') ++j;
    if (j > i) f(s.substr(i, j - i));
    i = j;
  }
}

// Does `field` equal base + suffix? (Avoids building the string on every lookup.)
bool name_is(std::string_view field, std::string_view base, std::string_view suffix) {
  return field.size() == base.size() + suffix.size() && field.substr(0, base.size()) == base &&
         field.substr(base.size()) == suffix;
}

std::string_view strip_transform_suffix(std::string_view name) {
  constexpr std::string_view kSuffix = "Transform";
  if (name.size() > kSuffix.size() && name.substr(name.size() - kSuffix.size()) == kSuffix)
    name.remove_suffix(kSuffix.size());
  return name;
}

std::string quoted_excerpt(std::string_view s) {
  constexpr std::size_t kMax = 60;
  std::string out = "'";
  out += s.substr(0, kMax);
  if (s.size() > kMax) out += "...";
  out += "'";
  return out;
}

std::string frame_key(std::size_t frame, std::string_view name) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "Seq_Frame%04zu_", frame);
  return std::string(buf) + std::string(name);
}

// "820 616     5" -> "820 616 5": values quoted in messages, with the file's padding removed.
std::string squash(std::string_view v) {
  std::string out;
  for_each_token(v, [&](std::string_view tok) {
    if (!out.empty()) out += ' ';
    out += tok;
  });
  return out;
}

bool parse_bool(std::string_view v, bool* out) {
  if (v == "True" || v == "true" || v == "TRUE" || v == "1") {
    *out = true;
    return true;
  }
  if (v == "False" || v == "false" || v == "FALSE" || v == "0") {
    *out = false;
    return true;
  }
  return false;
}

voidpf counting_alloc(voidpf opaque, uInt items, uInt size) {
  static_cast<detail::MhaInflater*>(opaque)->allocations++;
  return std::calloc(items, size);
}
void plain_free(voidpf, voidpf p) { std::free(p); }

}  // namespace

const char* mha_transform_state_name(MhaTransform::State s) {
  switch (s) {
    case MhaTransform::State::kOk:
      return "ok";
    case MhaTransform::State::kMissing:
      return "missing";
    case MhaTransform::State::kInvalid:
      return "invalid";
    case MhaTransform::State::kMalformed:
      return "malformed";
    case MhaTransform::State::kNonFinite:
      return "non_finite";
  }
  return "?";
}

MhaSequence::MhaSequence() = default;
MhaSequence::MhaSequence(const std::string& path) { open(path); }
MhaSequence::~MhaSequence() = default;
MhaSequence::MhaSequence(MhaSequence&&) noexcept = default;
MhaSequence& MhaSequence::operator=(MhaSequence&&) noexcept = default;

void MhaSequence::open(const std::string& path) {
  // Parse into a fresh object so that a failed open leaves *this as it was.
  MhaSequence fresh;
  fresh.open_impl(path);
  *this = std::move(fresh);
}

void MhaSequence::fail(int line, std::string_view key, const std::string& what) const {
  std::string msg = path_;
  if (line > 0) msg += ": line " + std::to_string(line);
  if (!key.empty()) msg += ": " + std::string(key);
  msg += ": " + what;
  throw std::runtime_error(msg);
}

void MhaSequence::open_impl(const std::string& path) {
  path_ = path;
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec)) fail(0, "", "is a directory, not a .mha file");
  errno = 0;
  file_.reset(std::fopen(path.c_str(), "rb"));
  if (!file_) fail(0, "", std::string("cannot open: ") + std::strerror(errno));
  if (fseeko(file_.get(), 0, SEEK_END) != 0) fail(0, "", "cannot seek (not a regular file?)");
  const off_t size = ftello(file_.get());
  if (size < 0 || fseeko(file_.get(), 0, SEEK_SET) != 0) fail(0, "", "cannot determine file size");
  file_size_ = static_cast<std::uint64_t>(size);
  if (file_size_ == 0) fail(0, "", "empty file (not a MetaIO sequence metafile)");

  parse_header();
  check_header();
  check_data();  // before the per-frame fields: a wrong DimSize is the root cause to report
  index_frames();

  if (compressed_) {
    inflater_.reset(new detail::MhaInflater);
    auto& inf = *inflater_;
    inf.in_capacity = kInputChunk;
    inf.in.reset(new unsigned char[inf.in_capacity]);
    inf.z.zalloc = counting_alloc;
    inf.z.zfree = plain_free;
    inf.z.opaque = inflater_.get();
    // 15 + 32: accept a zlib or a gzip wrapper (detected from the first bytes).
    if (inflateInit2(&inf.z, 15 + 32) != Z_OK) fail(0, "", "zlib: inflateInit failed");
    inf.initialised = true;
  }
  if (!rewind()) fail(0, "", "cannot seek to the pixel data");
}

void MhaSequence::parse_header() {
  std::FILE* f = file_.get();
  std::string line;
  std::uint64_t pos = 0;
  int lineno = 0;
  bool found_data_file = false;
  while (!found_data_file) {
    line.clear();
    int c = 0;
    bool eol = false;
    while ((c = std::getc(f)) != EOF) {
      ++pos;
      if (c == '\n') {
        eol = true;
        break;
      }
      line.push_back(static_cast<char>(c));
      if (line.size() > kMaxLineBytes)
        fail(lineno + 1, "", "header line longer than 1 MiB: corrupt header or binary data");
    }
    if (std::ferror(f)) fail(lineno + 1, "", "read error in the header");
    if (!eol && line.empty()) break;  // end of file
    // A header-only file (a tracker buffer) may end right after its last line.
    if (!eol && trim(line).substr(0, 15) != "ElementDataFile")
      fail(lineno + 1, "ElementDataFile",
           "missing: the file ends inside header line " + std::to_string(lineno + 1) +
               " (truncated header)");
    ++lineno;
    if (pos > kMaxHeaderBytes) fail(lineno, "", "header larger than 256 MiB: corrupt file");

    for (unsigned char ch : line) {
      if ((ch < 0x20 && ch != '\t' && ch != '\r') || ch == 0x7f) {
        char buf[160];
        std::snprintf(buf, sizeof buf,
                      "binary byte 0x%02x in the header: not a MetaIO text header, or "
                      "'ElementDataFile = LOCAL' is missing before the pixel data",
                      ch);
        fail(lineno, "", buf);
      }
    }
    const std::string_view text = trim(line);
    if (text.empty()) continue;
    const auto eq = text.find('=');
    if (eq == std::string_view::npos)
      fail(lineno, "", "expected 'Key = Value', got " + quoted_excerpt(text));
    const std::string_view key = trim(text.substr(0, eq));
    const std::string_view value = trim(text.substr(eq + 1));
    if (key.empty()) fail(lineno, "", "empty key in " + quoted_excerpt(text));

    constexpr std::string_view kSeq = "Seq_Frame";
    if (key.substr(0, kSeq.size()) == kSeq) {
      std::string_view rest = key.substr(kSeq.size());
      std::size_t digits = 0;
      while (digits < rest.size() && rest[digits] >= '0' && rest[digits] <= '9') ++digits;
      if (digits == 0 || digits > 9 || digits >= rest.size() || rest[digits] != '_' ||
          digits + 1 == rest.size())
        fail(lineno, key, "malformed per-frame key (expected Seq_FrameNNNN_<Name>)");
      long long idx = 0;
      parse_ll(rest.substr(0, digits), &idx);
      frame_fields_.push_back(FrameField{static_cast<std::size_t>(idx),
                                         std::string(rest.substr(digits + 1)), std::string(value),
                                         lineno});
      continue;
    }
    if (const Field* dup = find(key))
      fail(lineno, key, "duplicate key (first at line " + std::to_string(dup->line) + ")");
    header_.push_back(Field{std::string(key), std::string(value), lineno});
    if (key == "ElementDataFile") found_data_file = true;
  }
  last_line_ = lineno;
  if (!found_data_file)
    fail(lineno, "ElementDataFile",
         "missing: the header ends without 'ElementDataFile = LOCAL' (truncated header or "
         "not a MetaIO file)");
  data_offset_ = pos;
}

const MhaSequence::Field* MhaSequence::find(std::string_view key) const {
  for (const Field& f : header_)
    if (f.key == key) return &f;
  return nullptr;
}

const std::string* MhaSequence::header_value(std::string_view key) const {
  const Field* f = find(key);
  return f ? &f->value : nullptr;
}

void MhaSequence::check_header() {
  const Field* data_file = find("ElementDataFile");
  if (data_file->value != "LOCAL")
    fail(data_file->line, data_file->key,
         "'" + data_file->value + "': only LOCAL (pixel data in this file) is supported");

  const Field* ndims_f = find("NDims");
  if (!ndims_f) fail(0, "NDims", "missing");
  long long ndims = 0;
  if (!parse_ll(ndims_f->value, &ndims) || ndims < 2 || ndims > 3)
    fail(ndims_f->line, "NDims",
         "'" + ndims_f->value + "': must be 2 (one image) or 3 (an image sequence)");

  const Field* dim_f = find("DimSize");
  if (!dim_f) fail(0, "DimSize", "missing");
  long long dims[3] = {0, 0, 1};
  std::size_t n = 0;
  bool bad = false;
  for_each_token(dim_f->value, [&](std::string_view tok) {
    if (n < 3 && !parse_ll(tok, &dims[n])) bad = true;
    ++n;
  });
  if (n != static_cast<std::size_t>(ndims))
    fail(dim_f->line, "DimSize",
         "'" + squash(dim_f->value) + "': NDims = " + std::to_string(ndims) + " needs " +
             std::to_string(ndims) + " numbers (width height [frames])");
  if (bad) fail(dim_f->line, "DimSize", "'" + squash(dim_f->value) + "': not integers");
  // `0 0 N`: a tracker buffer without images (PLUS's two-file form; see the header).
  const bool no_images = dims[0] == 0 && dims[1] == 0;
  if (!no_images && (dims[0] < 1 || dims[0] > kMaxSide || dims[1] < 1 || dims[1] > kMaxSide))
    fail(dim_f->line, "DimSize",
         "'" + squash(dim_f->value) + "': width and height must be 1.." + std::to_string(kMaxSide) +
             ", or both 0 for a tracker buffer without images");
  if (dims[0] * dims[1] > kMaxFramePixels)  // keeps one frame within zlib's 32-bit counters
    fail(dim_f->line, "DimSize", "'" + squash(dim_f->value) + "': a frame larger than 1 Gi pixels");
  if (dims[2] < 0 || dims[2] > kMaxFrames)
    fail(dim_f->line, "DimSize",
         "'" + squash(dim_f->value) + "': frame count must be 0.." + std::to_string(kMaxFrames));
  width_ = static_cast<int>(dims[0]);
  height_ = static_cast<int>(dims[1]);
  // NDims 2 means one image; without images it says nothing about the count.
  frames_ = no_images && ndims == 2 ? 0 : static_cast<std::size_t>(dims[2]);
  dim_line_ = dim_f->line;
  if (const Field* o = find("UltrasoundImageOrientation")) orientation_ = o->value;
  // No pixels: the pixel keys describe nothing (PLUS writes MET_OTHER for a buffer that never
  // had an image), so they are not held against the file.
  if (no_images) return;

  const Field* type_f = find("ElementType");
  if (!type_f) fail(0, "ElementType", "missing");
  if (type_f->value != "MET_UCHAR")
    fail(type_f->line, "ElementType",
         "'" + type_f->value + "': only MET_UCHAR (8-bit grey) is supported");
  if (const Field* ch = find("ElementNumberOfChannels")) {
    long long c = 0;
    if (!parse_ll(ch->value, &c) || c != 1)
      fail(ch->line, ch->key, "'" + ch->value + "': only 1 channel (grey) is supported");
  }
  bool flag = false;
  if (const Field* b = find("BinaryData")) {
    if (!parse_bool(b->value, &flag)) fail(b->line, b->key, "'" + b->value + "': not True/False");
    if (!flag) fail(b->line, b->key, "False: ASCII pixel data is not supported");
  }
  for (const char* k : {"BinaryDataByteOrderMSB", "ElementByteOrderMSB"}) {
    // Irrelevant for 8-bit data, but a value other than True/False means a damaged header.
    if (const Field* b = find(k))
      if (!parse_bool(b->value, &flag)) fail(b->line, b->key, "'" + b->value + "': not True/False");
  }
  if (const Field* c = find("CompressedData")) {
    if (!parse_bool(c->value, &compressed_))
      fail(c->line, c->key, "'" + c->value + "': not True/False");
  }
}

void MhaSequence::index_frames() {
  std::stable_sort(frame_fields_.begin(), frame_fields_.end(),
                   [](const FrameField& a, const FrameField& b) {
                     return a.frame != b.frame ? a.frame < b.frame : a.name < b.name;
                   });
  if (!has_images() && frames_ == 0) count_frames_from_fields();
  for (std::size_t k = 0; k < frame_fields_.size(); ++k) {
    const FrameField& f = frame_fields_[k];
    if (f.frame >= frames_)
      fail(f.line, frame_key(f.frame, f.name),
           "frame " + std::to_string(f.frame) + " but DimSize has " + std::to_string(frames_) +
               " frames");
    if (k > 0 && frame_fields_[k - 1].frame == f.frame && frame_fields_[k - 1].name == f.name)
      fail(f.line, frame_key(f.frame, f.name),
           "duplicate key (first at line " + std::to_string(frame_fields_[k - 1].line) + ")");
  }
  frame_begin_.assign(frames_ + 1, frame_fields_.size());
  for (std::size_t k = frame_fields_.size(); k-- > 0;) frame_begin_[frame_fields_[k].frame] = k;
  for (std::size_t i = frames_; i-- > 0;)  // frames without fields: empty range
    frame_begin_[i] = std::min(frame_begin_[i], frame_begin_[i + 1]);

  timestamps_.resize(frames_);
  image_ok_.resize(frames_);
  for (std::size_t i = 0; i < frames_; ++i) {
    const FrameField* ts = nullptr;
    const FrameField* status = nullptr;
    for (std::size_t k = frame_begin_[i]; k < frame_begin_[i + 1]; ++k) {
      if (frame_fields_[k].name == "Timestamp") ts = &frame_fields_[k];
      if (frame_fields_[k].name == "ImageStatus") status = &frame_fields_[k];
    }
    if (!ts)
      fail(0, frame_key(i, "Timestamp"),
           "missing: frame " + std::to_string(i) + " of " + std::to_string(frames_) +
               " has no timestamp (every frame needs one)");
    double t = 0;
    if (!parse_double(ts->value, &t) || !std::isfinite(t) || std::fabs(t) > kMaxTimestampS)
      fail(ts->line, frame_key(i, "Timestamp"),
           quoted_excerpt(ts->value) + " is not a finite number of seconds");
    timestamps_[i] = t;
    image_ok_[i] = !status || status->value == "OK";
  }
}

void MhaSequence::count_frames_from_fields() {
  // A tracker buffer that does not say how many frames it has: the per-frame fields do. A gap
  // (a frame index without a Timestamp) is reported here, before anything of the claimed size
  // is allocated, with the message index_frames would give.
  if (frame_fields_.empty())
    fail(dim_line_, "DimSize",
         "no images and no per-frame fields: an empty tracker buffer (expected "
         "Seq_Frame0000_Timestamp and the frames' transforms)");
  const std::size_t n = frame_fields_.back().frame + 1;
  if (n > static_cast<std::size_t>(kMaxFrames))
    fail(frame_fields_.back().line,
         frame_key(frame_fields_.back().frame, frame_fields_.back().name),
         "frame index beyond " + std::to_string(kMaxFrames) + " frames");
  std::size_t expect = 0;
  for (std::size_t k = 0; k < frame_fields_.size();) {
    const std::size_t frame = frame_fields_[k].frame;
    bool has_ts = false;
    for (; k < frame_fields_.size() && frame_fields_[k].frame == frame; ++k)
      has_ts |= frame_fields_[k].name == "Timestamp";
    const std::size_t missing = frame > expect ? expect : (has_ts ? n : frame);
    if (missing < n)
      fail(0, frame_key(missing, "Timestamp"),
           "missing: frame " + std::to_string(missing) + " of " + std::to_string(n) +
               " has no timestamp (every frame needs one; this tracker buffer's frame count "
               "comes from its Seq_FrameNNNN fields)");
    expect = frame + 1;
  }
  frames_ = n;
}

void MhaSequence::check_data() {
  if (!has_images()) {
    // vtkPlusMetaImageSequenceIO::ReadImagePixels returns before reading when a frame has no
    // bytes: whatever follows the header of a tracker buffer is not pixel data.
    data_bytes_ = 0;
    compressed_ = false;
    return;
  }
  const std::uint64_t remaining = file_size_ - data_offset_;
  const std::uint64_t raw = static_cast<std::uint64_t>(frames_) * frame_bytes();
  const Field* dim_f = find("DimSize");
  if (!compressed_) {
    if (remaining != raw)
      fail(dim_f->line, "DimSize",
           "'" + squash(dim_f->value) + "' needs " + std::to_string(raw) +
               " bytes of pixel data but the file holds " + std::to_string(remaining) +
               " after the header (" +
               (remaining < raw ? "truncated data or DimSize too large"
                                : "DimSize too small, or trailing bytes") +
               ")");
    data_bytes_ = raw;
    return;
  }
  data_bytes_ = remaining;
  if (const Field* cs = find("CompressedDataSize")) {
    long long n = 0;
    if (!parse_ll(cs->value, &n) || n < 0)
      fail(cs->line, cs->key, quoted_excerpt(cs->value) + " is not a byte count");
    if (static_cast<std::uint64_t>(n) != remaining)
      fail(cs->line, cs->key,
           "says " + std::to_string(n) + " bytes but the file holds " + std::to_string(remaining) +
               " after the header (" +
               (static_cast<std::uint64_t>(n) > remaining ? "truncated file" : "trailing bytes") +
               ", or the size is wrong)");
  }
  if (raw > 0 && raw > kMaxInflateRatio * remaining + 64)
    fail(dim_f->line, "DimSize",
         "'" + squash(dim_f->value) + "' needs " + std::to_string(raw) + " bytes, more than " +
             std::to_string(remaining) + " compressed bytes can hold (wrong DimSize or " +
             "truncated data)");
  if (raw == 0) return;
  // Check the stream wrapper now, so that a file that is not zlib fails at open.
  unsigned char head[2] = {0, 0};
  if (remaining < 2 || fseeko(file_.get(), static_cast<off_t>(data_offset_), SEEK_SET) != 0 ||
      std::fread(head, 1, 2, file_.get()) != 2)
    fail(last_line_, "CompressedData", "no compressed data after the header");
  const bool zlib_header = (head[0] & 0x0f) == 8 && ((head[0] << 8) | head[1]) % 31 == 0;
  const bool gzip_header = head[0] == 0x1f && head[1] == 0x8b;
  if (!zlib_header && !gzip_header) {
    char buf[160];
    std::snprintf(buf, sizeof buf,
                  "True, but the data starts with 0x%02x 0x%02x, not a zlib or gzip header "
                  "(corrupt data)",
                  head[0], head[1]);
    fail(find("CompressedData")->line, "CompressedData", buf);
  }
}

double MhaSequence::timestamp(std::size_t i) const { return timestamps_.at(i); }

bool MhaSequence::image_ok(std::size_t i) const { return image_ok_.at(i) != 0; }

const std::string* MhaSequence::frame_field(std::size_t i, std::string_view name) const {
  if (i >= frames_) throw std::out_of_range("MhaSequence::frame_field: frame index");
  for (std::size_t k = frame_begin_[i]; k < frame_begin_[i + 1]; ++k)
    if (frame_fields_[k].name == name) return &frame_fields_[k].value;
  return nullptr;
}

MhaTransform MhaSequence::transform_lookup(std::size_t i, std::string_view name) const {
  if (i >= frames_) throw std::out_of_range("MhaSequence::transform_lookup: frame index");
  const std::string_view base = strip_transform_suffix(name);
  const FrameField* value = nullptr;
  const FrameField* status = nullptr;
  for (std::size_t k = frame_begin_[i]; k < frame_begin_[i + 1]; ++k) {
    const FrameField& f = frame_fields_[k];
    if (name_is(f.name, base, "Transform")) value = &f;
    if (name_is(f.name, base, "TransformStatus")) status = &f;
  }
  MhaTransform t;
  if (!value) return t;  // kMissing
  t.line = value->line;
  // PLUS writes some matrix (often identity) for an invalid transform: status decides first.
  if (status && status->value != "OK") {
    t.state = MhaTransform::State::kInvalid;
    return t;
  }
  double v[16];
  std::size_t n = 0;
  bool numeric = true;
  for_each_token(value->value, [&](std::string_view tok) {
    if (n < 16 && !parse_double(tok, &v[n])) numeric = false;
    ++n;
  });
  if (n != 16 || !numeric) {
    t.state = MhaTransform::State::kMalformed;
    return t;
  }
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c) t.matrix(r, c) = v[r * 4 + c];
  t.state = t.matrix.allFinite() ? MhaTransform::State::kOk : MhaTransform::State::kNonFinite;
  return t;
}

std::optional<Eigen::Matrix4d> MhaSequence::transform(std::size_t i, std::string_view name) const {
  const MhaTransform t = transform_lookup(i, name);
  if (t.state != MhaTransform::State::kOk) return std::nullopt;
  return t.matrix;
}

std::vector<std::string> MhaSequence::transform_names() const {
  std::vector<std::string> names;
  constexpr std::string_view kSuffix = "Transform";
  for (const FrameField& f : frame_fields_) {
    const std::string_view n = f.name;
    if (n.size() > kSuffix.size() && n.substr(n.size() - kSuffix.size()) == kSuffix)
      names.emplace_back(n.substr(0, n.size() - kSuffix.size()));
  }
  std::sort(names.begin(), names.end());
  names.erase(std::unique(names.begin(), names.end()), names.end());
  return names;
}

std::size_t MhaSequence::inflate_allocations() const {
  return inflater_ ? inflater_->allocations : 0;
}

bool MhaSequence::set_error(const char* fmt, ...) noexcept {
  failed_ = true;
  va_list ap;
  va_start(ap, fmt);
  std::vsnprintf(error_, sizeof error_, fmt, ap);
  va_end(ap);
  return false;
}

bool MhaSequence::rewind() noexcept {
  next_ = 0;
  failed_ = false;
  stream_ended_ = false;
  error_[0] = '\0';
  compressed_left_ = compressed_ ? data_bytes_ : 0;
  if (inflater_) {
    inflater_->z.next_in = nullptr;
    inflater_->z.avail_in = 0;
    if (inflateReset(&inflater_->z) != Z_OK) return set_error("zlib: inflateReset failed");
  }
  if (!file_ || fseeko(file_.get(), static_cast<off_t>(data_offset_), SEEK_SET) != 0)
    return set_error("%s: cannot seek to the pixel data", path_.c_str());
  return true;
}

bool MhaSequence::read_next_frame(std::uint8_t* dst) noexcept {
  if (failed_ || !file_ || next_ >= frames_) return false;
  const bool ok = compressed_ ? read_inflate(dst) : read_raw(dst);
  if (ok) ++next_;
  return ok;
}

bool MhaSequence::read_raw(std::uint8_t* dst) noexcept {
  const std::size_t want = frame_bytes();
  const std::size_t got = std::fread(dst, 1, want, file_.get());
  if (got != want)
    return set_error("%s: frame %zu: pixel data truncated (%zu of %zu bytes%s)", path_.c_str(),
                     next_, got, want, std::ferror(file_.get()) ? ", read error" : "");
  return true;
}

bool MhaSequence::read_inflate(std::uint8_t* dst) noexcept {
  detail::MhaInflater& inf = *inflater_;
  z_stream& z = inf.z;
  if (stream_ended_)
    return set_error("%s: frame %zu: the zlib stream ended after %zu frames, DimSize says %zu",
                     path_.c_str(), next_, next_, frames_);
  z.next_out = dst;
  z.avail_out = static_cast<uInt>(frame_bytes());
  while (z.avail_out > 0) {
    if (z.avail_in == 0) {
      if (compressed_left_ == 0)
        return set_error(
            "%s: frame %zu: compressed data ends %u bytes into the frame "
            "(truncated data)",
            path_.c_str(), next_, static_cast<unsigned>(frame_bytes() - z.avail_out));
      const std::size_t want =
          static_cast<std::size_t>(std::min<std::uint64_t>(inf.in_capacity, compressed_left_));
      const std::size_t got = std::fread(inf.in.get(), 1, want, file_.get());
      if (got == 0)
        return set_error("%s: frame %zu: file ends inside the compressed data%s", path_.c_str(),
                         next_, std::ferror(file_.get()) ? " (read error)" : " (truncated)");
      compressed_left_ -= got;
      z.next_in = inf.in.get();
      z.avail_in = static_cast<uInt>(got);
    }
    const int rc = inflate(&z, Z_NO_FLUSH);
    if (rc == Z_STREAM_END) {
      stream_ended_ = true;
      if (z.avail_out > 0)
        return set_error(
            "%s: frame %zu: the zlib stream ends %u bytes into the frame "
            "(DimSize larger than the data)",
            path_.c_str(), next_, static_cast<unsigned>(frame_bytes() - z.avail_out));
      break;
    }
    if (rc == Z_BUF_ERROR && z.avail_in == 0) continue;  // needs more input: loop reads it
    if (rc != Z_OK)
      return set_error("%s: frame %zu: corrupt compressed data (zlib: %s)", path_.c_str(), next_,
                       z.msg ? z.msg : zError(rc));
  }
  if (next_ + 1 == frames_ && !stream_ended_) return finish_stream();
  return true;
}

bool MhaSequence::finish_stream() noexcept {
  // The last frame is full; the stream must end here. Inflating up to Z_STREAM_END checks the
  // adler32 trailer, so corruption that happened to decode (deflate has no per-block check) is
  // still caught, and surplus pixel data means DimSize is wrong.
  detail::MhaInflater& inf = *inflater_;
  z_stream& z = inf.z;
  unsigned char extra = 0;
  for (;;) {
    z.next_out = &extra;
    z.avail_out = 1;
    if (z.avail_in == 0 && compressed_left_ > 0) {
      const std::size_t want =
          static_cast<std::size_t>(std::min<std::uint64_t>(inf.in_capacity, compressed_left_));
      const std::size_t got = std::fread(inf.in.get(), 1, want, file_.get());
      if (got == 0)
        return set_error("%s: frame %zu: file ends inside the compressed data (truncated)",
                         path_.c_str(), next_);
      compressed_left_ -= got;
      z.next_in = inf.in.get();
      z.avail_in = static_cast<uInt>(got);
    }
    const int rc = inflate(&z, Z_NO_FLUSH);
    if (z.avail_out == 0)
      return set_error(
          "%s: the zlib stream holds more pixel data than DimSize's %zu frames "
          "(corrupt data, or DimSize too small)",
          path_.c_str(), frames_);
    if (rc == Z_STREAM_END) {
      stream_ended_ = true;
      return true;
    }
    if (rc == Z_BUF_ERROR && z.avail_in == 0 && compressed_left_ == 0)
      return set_error("%s: frame %zu: the zlib stream is truncated (no end marker)", path_.c_str(),
                       next_);
    if (rc != Z_OK && rc != Z_BUF_ERROR)
      return set_error("%s: frame %zu: corrupt compressed data (zlib: %s)", path_.c_str(), next_,
                       z.msg ? z.msg : zError(rc));
  }
}

}  // namespace echosight
