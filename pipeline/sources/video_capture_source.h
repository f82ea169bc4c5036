#pragma once
// VideoCaptureSource: a V4L2 capture device (`/dev/videoN`, live) or a video file (replay)
// through OpenCV's VideoCapture. Colour frames are converted to grey; frames of another size
// than the configured one are rejected (bad_size), decode failures mid-stream as corrupt.
// Timestamps: a device's driver stamp (CAP_PROP_POS_MSEC, CLOCK_MONOTONIC for V4L2 buffers)
// when it is plausible (within 1 s of now), else the time read() returned; a file's
// presentation time (CAP_PROP_POS_MSEC) shifted onto the run's time base.
// Allocation: OpenCV / FFmpeg decoders allocate internally (documented exception).
#include <opencv2/core.hpp>
#include <opencv2/videoio.hpp>
#include <string>

#include "sources/frame_source.h"

namespace echosight {

class VideoCaptureSource final : public FrameSource {
 public:
  // width/height: expected frame size (0 = take the stream's). Throws if it cannot be opened.
  VideoCaptureSource(const std::string& uri, int width, int height);
  const char* name() const override { return live_ ? "v4l2" : "video_file"; }
  int width() const override { return width_; }
  int height() const override { return height_; }
  bool is_live() const override { return live_; }
  std::optional<TimeNs> first_timestamp_ns() const override;
  std::optional<std::uint64_t> frame_count() const override;
  ReadResult read(std::uint8_t* dst, FrameInfo* info) noexcept override;

 private:
  cv::VideoCapture cap_;
  bool live_ = false;
  int width_ = 0, height_ = 0;
  std::uint64_t index_ = 0;
  int consecutive_failures_ = 0;
  cv::Mat frame_, grey_;
};

}  // namespace echosight
