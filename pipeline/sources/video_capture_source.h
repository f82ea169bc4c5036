#pragma once
// VideoCaptureSource: frames through OpenCV's VideoCapture from
// - a V4L2 capture device (`/dev/videoN`): live;
// - a named pipe (FIFO) carrying a video stream FFmpeg can demux, with
//   frames.stream_decoder = "ffmpeg": live. A YUV4MPEG2 stream on a FIFO (the default
//   decoder, "y4m") goes to Y4mPipeSource instead, which reads it without allocating;
// - a video file: a replay.
// Colour frames are converted to grey; frames of another size than the configured one are
// rejected (bad_size), decode failures mid-stream as corrupt.
// Timestamps: a device's driver stamp (CAP_PROP_POS_MSEC, CLOCK_MONOTONIC for V4L2 buffers)
// when it is plausible (within 1 s of now), else the time read() returned; a stream's frames
// the time their first bytes arrived (a pipe carries no capture clock); a file's presentation time
// (CAP_PROP_POS_MSEC) shifted onto the run's time base.
// A stream frame is stamped when its first bytes arrive (read() polls for them). One whose
// bytes were already waiting, possibly for longer than 2 ms or since before the previous frame
// had been read, waited in a backlog (at open, or when the daemon fell behind); one handed
// over while the bytes polled for stay in the pipe came from FFmpeg's own buffers (the first
// after an open). Their arrival times are not their capture times, so they are rejected as
// stale_in_pipe (counted `stream_stale_frames`). The writer must not block on
// a slow reader (a capture device does not): echosight-sim-video drops a frame the pipe has
// no room for.
// A stream that breaks (its writer went away, possibly mid-frame) is reopened when a writer is
// back, counted (`stream_breaks`, `stream_reopens`); with no writer for `reconnect_s` the
// source ends. The source holds its own non-blocking read end of the pipe, so it can see
// whether a writer is there without blocking in open(2).
// Allocation: OpenCV / FFmpeg decoders allocate internally (documented exception).
#include <atomic>
#include <opencv2/core.hpp>
#include <string>

#include "pipeline/imageio/opencv_io.h"
#include "pipeline/sources/frame_source.h"

namespace echosight {

class VideoCaptureSource final : public FrameSource {
 public:
  // width/height: expected frame size (0 = take the stream's). Throws if it cannot be opened.
  // A FIFO is opened when its first writer connects, waiting at most reconnect_s.
  VideoCaptureSource(const std::string& uri, int width, int height, double reconnect_s = 2.0);
  ~VideoCaptureSource() override;
  VideoCaptureSource(const VideoCaptureSource&) = delete;
  VideoCaptureSource& operator=(const VideoCaptureSource&) = delete;

  const char* name() const override;
  int width() const override { return width_; }
  int height() const override { return height_; }
  bool is_live() const override { return kind_ != Kind::kFile; }
  std::optional<TimeNs> first_timestamp_ns() const override;
  std::optional<std::uint64_t> frame_count() const override;
  ReadResult read(std::uint8_t* dst, FrameInfo* info) noexcept override;
  std::vector<std::pair<std::string, std::uint64_t>> source_counters() const override;

 private:
  enum class Kind { kDevice, kStream, kFile };
  bool open_stream() noexcept;

  std::string uri_;
  Kind kind_ = Kind::kFile;
  imageio::VideoCapture cap_;
  bool cap_open_ = false;
  int hold_fd_ = -1;  // kStream: our own O_NONBLOCK read end
  int width_ = 0, height_ = 0;
  TimeNs reconnect_ns_ = 0;
  TimeNs broken_since_ns_ = 0;  // kStream: when the current break began (0: not broken)
  std::uint64_t index_ = 0;
  TimeNs last_read_ns_ = -1;      // kStream: when the last frame was read (fifo_stream.h)
  bool next_is_backlog_ = false;  // bytes were waiting when the last frame had been read
  // FFmpeg reads a stream through its own buffer (64 KB seen at open): a frame smaller than
  // that may already sit in it, whole, while the pipe is empty, and polling would then wait
  // for the next frame's bytes. Frames under 256 KB are stamped when read() returns (their
  // decode is quick); the scanner's (820 x 616 = 505 KB) are polled for.
  static constexpr long kMinPolledFrameBytes = 256 * 1024;
  int consecutive_failures_ = 0;
  cv::Mat frame_, grey_;
  std::atomic<std::uint64_t> stale_{0}, breaks_{0}, reopens_{0};
};

}  // namespace echosight
