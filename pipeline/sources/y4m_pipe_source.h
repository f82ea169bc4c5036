#pragma once
// Y4mPipeSource: a live YUV4MPEG2 stream on a named pipe (FIFO), read without FFmpeg: what
// `echosight-sim-video`, `ffmpeg -f yuv4mpegpipe` and a capture process in front of the daemon
// write. The luma plane of each frame is read into a buffer sized at open and copied into the
// frame pool slot when the frame is whole (a frame can span several read() calls, and the
// grabber may hand over another slot on each); chroma planes are read into a fixed scratch
// buffer and dropped.
// frames.stream_decoder = "ffmpeg" selects VideoCaptureSource for other stream formats.
//
// Contract
// - Constructor (main thread): opens its own non-blocking read end, waits up to reconnect_s
//   for a writer and its stream header, and throws std::runtime_error naming the pipe and what
//   is wrong (no writer, not YUV4MPEG2, a colour space with more than 8 bits per sample, no
//   size). May allocate there.
// - read() (grabber thread): no heap allocation, no locks, no exceptions. It never blocks for
//   more than 100 ms: a frame still arriving is kept and resumed on the next call (kRetry), so
//   a stop request is seen in between.
// Timestamps: a pipe carries no capture clock, so a frame is stamped when its first bytes
// arrive (read() polls for them). A frame whose bytes were already waiting (since before the
// previous frame had been read, for longer than 2 ms, more than half a frame of
// them, or at open: fifo_stream.h) arrived at an unknown time: it is read and rejected as
// stale_in_pipe
// (`stream_stale_frames`) rather than mis-stamped. The writer must not block on a slow reader
// (echosight-sim-video drops a frame the pipe has no room for).
// Faults: a stream that breaks (every writer gone, possibly mid-frame: the torn frame is
// dropped) is counted (`stream_breaks`) and picked up again when a writer is back and has sent
// its stream header (`stream_reopens`); with no writer for reconnect_s the source ends. A
// frame header that is not `FRAME...` (a writer replaced without the reader seeing it go, a
// corrupted stream) is rejected as corrupt once per bad stretch (`stream_bad_headers`); the
// reader resynchronises at the next `FRAME` or `YUV4MPEG2` line. Frames of another size than
// the configured one are read and rejected as bad_size.
#include <atomic>
#include <cstdint>
#include <memory>
#include <string>

#include "pipeline/sources/frame_source.h"

namespace echosight {

// The YUV4MPEG2 stream header ("YUV4MPEG2 W820 H616 F30:1 Ip A1:1 Cmono"): what a reader
// needs of it. parse() is false, with what is wrong in why (when why_cap > 0), for a line that
// is not one; it allocates nothing (it runs on the grabber thread when a writer comes back).
struct Y4mStreamHeader {
  int width = 0, height = 0;
  std::size_t luma_bytes = 0, chroma_bytes = 0;  // per frame, after the FRAME line
  char colour[16] = "420jpeg";                   // the C parameter (420jpeg when absent)
  static bool parse(const char* line, std::size_t n, Y4mStreamHeader* out, char* why,
                    std::size_t why_cap) noexcept;
};

class Y4mPipeSource final : public FrameSource {
 public:
  // width/height: expected frame size (0 = the stream's).
  Y4mPipeSource(const std::string& fifo, int width, int height, double reconnect_s = 2.0);
  ~Y4mPipeSource() override;
  Y4mPipeSource(const Y4mPipeSource&) = delete;
  Y4mPipeSource& operator=(const Y4mPipeSource&) = delete;

  const char* name() const override { return "video_stream"; }
  int width() const override { return width_; }
  int height() const override { return height_; }
  bool is_live() const override { return true; }
  ReadResult read(std::uint8_t* dst, FrameInfo* info) noexcept override;
  std::vector<std::pair<std::string, std::uint64_t>> source_counters() const override;

 private:
  enum class State { kStreamHeader, kFrameHeader, kLuma, kChroma, kBroken };
  enum class Fill { kData, kNone, kEof };
  enum class Line { kDone, kWait, kEof, kTooLong };
  Fill fill(int timeout_ms) noexcept;  // more bytes into in_ (poll up to timeout_ms)
  Line take_line(TimeNs deadline) noexcept;
  bool bad_header(FrameInfo* info) noexcept;  // true: report this one (first of a stretch)
  std::size_t pending() const noexcept;       // bytes buffered here and in the pipe
  // Reads need bytes (into dst, or dropped when dst is null) until deadline; true when whole.
  bool take_payload(std::uint8_t* dst, std::size_t need, TimeNs deadline, bool* eof) noexcept;
  void enter_broken() noexcept;

  std::string path_;
  int fd_ = -1;
  int width_ = 0, height_ = 0;
  TimeNs reconnect_ns_ = 0;
  Y4mStreamHeader stream_;

  State state_ = State::kStreamHeader;
  static constexpr std::size_t kInSize = 64 * 1024, kMaxLine = 1024;
  std::uint8_t in_[kInSize];
  std::size_t in_begin_ = 0, in_end_ = 0;
  char line_[kMaxLine];
  std::size_t line_n_ = 0;
  bool line_overflow_ = false;
  std::uint8_t skip_[16 * 1024];           // chroma, and the luma of a frame of the wrong size
  std::unique_ptr<std::uint8_t[]> frame_;  // width_ x height_: the luma being read

  // The frame being read (its stamp and verdict are fixed by its first bytes).
  TimeNs arrival_ns_ = 0;
  bool frame_started_ = false, frame_stale_ = false, frame_wrong_size_ = false;
  std::size_t got_ = 0;
  bool in_bad_stretch_ = false;

  TimeNs last_read_ns_ = -1;
  bool next_is_backlog_ = false;
  TimeNs broken_since_ns_ = 0;
  std::uint64_t index_ = 0;
  std::atomic<std::uint64_t> stale_{0}, breaks_{0}, reopens_{0}, bad_headers_{0};
};

}  // namespace echosight
