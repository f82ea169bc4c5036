#include "sources/video_capture_source.h"

#include <cmath>
#include <stdexcept>

#include "sources/image_folder_source.h"

namespace echosight {

VideoCaptureSource::VideoCaptureSource(const std::string& uri, int width, int height)
    : width_(width), height_(height) {
  live_ = uri.rfind("/dev/video", 0) == 0;
  // Name the backend: letting OpenCV probe every one for a file also wakes camera back ends
  // (libdc1394 / libusb) that leak at shutdown and print errors for nothing.
  const bool ok = live_ ? cap_.open(uri, cv::CAP_V4L2) : cap_.open(uri, cv::CAP_FFMPEG);
  if (!ok || !cap_.isOpened())
    throw std::runtime_error(uri + ": OpenCV VideoCapture cannot open it");
  if (live_ && width_ > 0 && height_ > 0) {
    cap_.set(cv::CAP_PROP_FRAME_WIDTH, width_);
    cap_.set(cv::CAP_PROP_FRAME_HEIGHT, height_);
  }
  const int w = static_cast<int>(cap_.get(cv::CAP_PROP_FRAME_WIDTH));
  const int h = static_cast<int>(cap_.get(cv::CAP_PROP_FRAME_HEIGHT));
  if (width_ <= 0 || height_ <= 0) {
    width_ = w;
    height_ = h;
  }
  if (width_ <= 0 || height_ <= 0) throw std::runtime_error(uri + ": stream reports no frame size");
}

std::optional<TimeNs> VideoCaptureSource::first_timestamp_ns() const {
  if (live_) return std::nullopt;
  return 0;
}

std::optional<std::uint64_t> VideoCaptureSource::frame_count() const {
  if (live_) return std::nullopt;
  const double n = cap_.get(cv::CAP_PROP_FRAME_COUNT);
  if (!(n > 0)) return std::nullopt;
  return static_cast<std::uint64_t>(n);
}

FrameSource::ReadResult VideoCaptureSource::read(std::uint8_t* dst, FrameInfo* info) noexcept {
  try {
    if (!cap_.read(frame_)) {
      if (live_ && ++consecutive_failures_ < 100) return ReadResult::kRetry;
      return ReadResult::kEnd;
    }
    consecutive_failures_ = 0;
    const TimeNs now = monotonic_ns();
    const double ms = cap_.get(cv::CAP_PROP_POS_MSEC);
    info->source_index = index_++;
    if (live_) {
      const TimeNs drv = static_cast<TimeNs>(ms * 1e6);
      info->t_capture_ns = (std::isfinite(ms) && std::llabs(now - drv) < kNsPerSecond) ? drv : now;
    } else {
      info->t_capture_ns = static_cast<TimeNs>(ms * 1e6) + shift_ns_;
    }
    info->reject = copy_as_grey(frame_, width_, height_, dst, &grey_);
  } catch (const std::exception&) {
    info->reject = FrameReject::kCorrupt;
  }
  return info->reject == FrameReject::kNone ? ReadResult::kFrame : ReadResult::kRejected;
}

}  // namespace echosight
