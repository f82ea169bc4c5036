#pragma once
// MhaSequence: reader for PLUS / MetaIO sequence metafiles (.mha, .igs.mha).
//
// open() parses the whole text header (global keys and every Seq_FrameNNNN_<Name> field) and
// checks it against the size of the pixel data, so that a bad file fails there, on the main
// thread, with one message naming the file, the header line, the key and what is wrong.
// Pixel data is streamed afterwards, one frame per read_next_frame() call: plain data is read
// with fread straight into the caller's buffer; zlib data (CompressedData = True) is inflated
// with one persistent z_stream straight into the caller's buffer. After the first frame (zlib
// allocates its window lazily there) read_next_frame() allocates nothing.
//
// Supported: NDims 2 or 3, ElementType MET_UCHAR, ElementNumberOfChannels 1,
// ElementDataFile = LOCAL. See docs/plus-metafile.md.
//
// PLUS's two-file form (docs/file-formats.md): a tracker buffer has no images, written by PLUS
// and its tools as `DimSize = 0 0 N`; vtkPlusMetaImageSequenceIO::ReadImageHeader treats a zero
// width or height as "no image data" and ReadImagePixels then reads nothing. Here `0 0 N` (or
// `0 0` / `0 0 0` with NDims 2 / 3) opens as has_images() == false: ElementType and the other
// pixel keys are not checked, bytes after the header are ignored as PLUS ignores them, and the
// frame count is N or, when N is absent or 0, the highest Seq_FrameNNNN index + 1 (every frame
// still needs its Timestamp). A video buffer is an ordinary file without transform fields.
#include <Eigen/Core>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace echosight {

namespace detail {
struct MhaInflater;  // z_stream + input buffer; defined in mha_sequence.cpp (keeps zlib.h private)
struct MhaInflaterDeleter {
  void operator()(MhaInflater* p) const noexcept;
};
struct FileCloser {
  void operator()(std::FILE* f) const noexcept;
};
}  // namespace detail

// One per-frame transform field, as found in the file.
struct MhaTransform {
  enum class State : std::uint8_t {
    kOk,         // present, 16 finite numbers, status OK (or no status field)
    kMissing,    // no Seq_FrameNNNN_<Name>Transform field for this frame
    kInvalid,    // <Name>TransformStatus is not OK (the tracker lost the tool)
    kMalformed,  // not exactly 16 numbers
    kNonFinite,  // a NaN or inf among the 16 numbers
  };
  State state = State::kMissing;
  Eigen::Matrix4d matrix = Eigen::Matrix4d::Identity();  // row-major in the file; mm
  int line = 0;  // header line of the transform field (0 when missing)
};
const char* mha_transform_state_name(MhaTransform::State s);

class MhaSequence {
 public:
  MhaSequence();
  explicit MhaSequence(const std::string& path);  // open(path)
  ~MhaSequence();
  MhaSequence(MhaSequence&&) noexcept;
  MhaSequence& operator=(MhaSequence&&) noexcept;
  MhaSequence(const MhaSequence&) = delete;
  MhaSequence& operator=(const MhaSequence&) = delete;

  // Parses the header and positions the reader at frame 0. Throws std::runtime_error
  // ("<path>: line N: <Key>: <what is wrong>"). On failure *this is left unchanged.
  void open(const std::string& path);
  bool is_open() const { return file_ != nullptr; }
  const std::string& path() const { return path_; }

  // False for a tracker buffer (DimSize 0 0 N): width() == height() == frame_bytes() == 0.
  bool has_images() const { return width_ > 0 && height_ > 0; }
  int width() const { return width_; }
  int height() const { return height_; }
  std::size_t frame_count() const { return frames_; }
  std::size_t frame_bytes() const { return static_cast<std::size_t>(width_) * height_; }
  bool compressed() const { return compressed_; }
  std::uint64_t data_offset() const { return data_offset_; }  // first byte after the header
  std::uint64_t data_bytes() const { return data_bytes_; }    // bytes of (compressed) data
  // UltrasoundImageOrientation (e.g. "MFA"), "" when absent. Frames are delivered as stored.
  const std::string& image_orientation() const { return orientation_; }
  // Value of a global header key, nullptr when absent.
  const std::string* header_value(std::string_view key) const;

  // Per-frame fields; i < frame_count() (std::out_of_range otherwise).
  double timestamp(std::size_t i) const;  // seconds (Seq_FrameNNNN_Timestamp)
  bool image_ok(std::size_t i) const;     // ImageStatus is OK or absent
  const std::string* frame_field(std::size_t i, std::string_view name) const;
  // Transform by name without the "Transform" suffix ("ProbeToTracker"; a trailing
  // "Transform" is accepted too). Never throws for a valid i.
  MhaTransform transform_lookup(std::size_t i, std::string_view name) const;
  // The matrix when present, well-formed and its status is OK; nullopt otherwise.
  std::optional<Eigen::Matrix4d> transform(std::size_t i, std::string_view name) const;
  // Every "<Name>" with a Seq_Frame*_<Name>Transform field, sorted.
  std::vector<std::string> transform_names() const;

  // Streams the next frame's frame_bytes() pixels into dst. Returns false at the end of the
  // sequence or on a data error; failed() then tells which, error() says what went wrong.
  // noexcept and allocation-free after the first frame.
  bool read_next_frame(std::uint8_t* dst) noexcept;
  std::size_t next_frame() const { return next_; }
  bool failed() const { return failed_; }
  const char* error() const { return error_; }
  // Back to frame 0 (reuses the inflater; no allocation). False if the file cannot seek.
  bool rewind() noexcept;
  // zlib allocations made so far (counted through zalloc); lets tests check the no-allocation
  // promise of read_next_frame.
  std::size_t inflate_allocations() const;

 private:
  struct Field {
    std::string key;
    std::string value;
    int line = 0;
  };
  struct FrameField {
    std::size_t frame = 0;
    std::string name;  // the part after Seq_FrameNNNN_
    std::string value;
    int line = 0;
  };

  void open_impl(const std::string& path);
  void parse_header();
  void check_header();
  void index_frames();
  void count_frames_from_fields();
  void check_data();
  const Field* find(std::string_view key) const;
  [[noreturn]] void fail(int line, std::string_view key, const std::string& what) const;
  bool set_error(const char* fmt, ...) noexcept __attribute__((format(printf, 2, 3)));
  bool read_raw(std::uint8_t* dst) noexcept;
  bool read_inflate(std::uint8_t* dst) noexcept;
  bool finish_stream() noexcept;

  std::string path_;
  std::unique_ptr<std::FILE, detail::FileCloser> file_;
  std::unique_ptr<detail::MhaInflater, detail::MhaInflaterDeleter> inflater_;
  std::uint64_t file_size_ = 0;
  std::uint64_t data_offset_ = 0;
  std::uint64_t data_bytes_ = 0;
  int last_line_ = 0;
  int dim_line_ = 0;  // header line of DimSize
  int width_ = 0;
  int height_ = 0;
  std::size_t frames_ = 0;
  bool compressed_ = false;
  std::string orientation_;
  std::vector<Field> header_;
  std::vector<FrameField> frame_fields_;  // sorted by (frame, name)
  std::vector<std::size_t> frame_begin_;  // frame_fields_ range of frame i: [begin[i], begin[i+1])
  std::vector<double> timestamps_;
  std::vector<std::uint8_t> image_ok_;

  // Streaming state.
  std::size_t next_ = 0;
  std::uint64_t compressed_left_ = 0;  // compressed bytes not yet handed to zlib
  bool stream_ended_ = false;
  bool failed_ = false;
  char error_[512] = {};
};

}  // namespace echosight
