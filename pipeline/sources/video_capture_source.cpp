#include "pipeline/sources/video_capture_source.h"

#include <fcntl.h>
#include <poll.h>
#include <sys/ioctl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cmath>
#include <cstdlib>
#include <stdexcept>
#include <thread>

#include "pipeline/sources/fifo_stream.h"
#include "pipeline/sources/image_folder_source.h"

namespace echosight {

VideoCaptureSource::VideoCaptureSource(const std::string& uri, int width, int height,
                                       double reconnect_s)
    : uri_(uri), width_(width), height_(height), reconnect_ns_(ns_from_seconds(reconnect_s)) {
  imageio::require();  // a missing plugin is a start-up error naming where it was looked for
  struct stat st {};
  if (uri.rfind("/dev/video", 0) == 0)
    kind_ = Kind::kDevice;
  else if (::stat(uri.c_str(), &st) == 0 && S_ISFIFO(st.st_mode))
    kind_ = Kind::kStream;
  if (kind_ == Kind::kStream) {
    // A live stream's frames are stamped when read: FFmpeg's stream probe must not hold back
    // a second of them at open (they would then arrive together). The y4m header says it all.
    ::setenv("OPENCV_FFMPEG_CAPTURE_OPTIONS", "probesize;32|analyzeduration;0|fflags;nobuffer", 0);
    hold_fd_ = ::open(uri.c_str(), O_RDONLY | O_NONBLOCK | O_CLOEXEC);
    if (hold_fd_ < 0) throw std::runtime_error(uri + ": cannot open the pipe for reading");
    const TimeNs deadline = monotonic_ns() + reconnect_ns_;
    while (fifo_writer(hold_fd_) != FifoWriter::kConnected) {
      if (monotonic_ns() > deadline) {
        ::close(hold_fd_);
        throw std::runtime_error(uri + ": no video stream on the pipe within " +
                                 std::to_string(reconnect_s) + " s (is its writer running?)");
      }
      drain_dead_writer(hold_fd_);
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
  }
  // Name the backend: letting OpenCV probe every one for a file also wakes camera back ends
  // (libdc1394 / libusb) that leak at shutdown and print errors for nothing.
  cap_open_ =
      kind_ == Kind::kDevice ? cap_.open(uri, cv::CAP_V4L2) : cap_.open(uri, cv::CAP_FFMPEG);
  if (!cap_open_ || !cap_.isOpened()) {
    if (hold_fd_ >= 0) ::close(hold_fd_);
    throw std::runtime_error(uri + ": OpenCV VideoCapture cannot open it");
  }
  if (kind_ == Kind::kDevice && width_ > 0 && height_ > 0) {
    cap_.set(cv::CAP_PROP_FRAME_WIDTH, width_);
    cap_.set(cv::CAP_PROP_FRAME_HEIGHT, height_);
  }
  const int w = static_cast<int>(cap_.get(cv::CAP_PROP_FRAME_WIDTH));
  const int h = static_cast<int>(cap_.get(cv::CAP_PROP_FRAME_HEIGHT));
  if (width_ <= 0 || height_ <= 0) {
    width_ = w;
    height_ = h;
  }
  if (width_ <= 0 || height_ <= 0) {
    if (hold_fd_ >= 0) ::close(hold_fd_);
    throw std::runtime_error(uri + ": stream reports no frame size");
  }
}

VideoCaptureSource::~VideoCaptureSource() {
  if (hold_fd_ >= 0) ::close(hold_fd_);
}

const char* VideoCaptureSource::name() const {
  switch (kind_) {
    case Kind::kDevice:
      return "v4l2";
    case Kind::kStream:
      return "video_stream";
    case Kind::kFile:
      break;
  }
  return "video_file";
}

std::optional<TimeNs> VideoCaptureSource::first_timestamp_ns() const {
  if (kind_ != Kind::kFile) return std::nullopt;
  return 0;
}

std::optional<std::uint64_t> VideoCaptureSource::frame_count() const {
  if (kind_ != Kind::kFile) return std::nullopt;
  const double n = cap_.get(cv::CAP_PROP_FRAME_COUNT);
  if (!(n > 0)) return std::nullopt;
  return static_cast<std::uint64_t>(n);
}

std::vector<std::pair<std::string, std::uint64_t>> VideoCaptureSource::source_counters() const {
  if (kind_ != Kind::kStream) return {};
  return {{"stream_stale_frames", stale_.load(std::memory_order_relaxed)},
          {"stream_breaks", breaks_.load(std::memory_order_relaxed)},
          {"stream_reopens", reopens_.load(std::memory_order_relaxed)}};
}

bool VideoCaptureSource::open_stream() noexcept {
  try {
    cap_.release();
    cap_open_ = cap_.open(uri_, cv::CAP_FFMPEG) && cap_.isOpened();
  } catch (const std::exception&) {
    cap_open_ = false;
  }
  return cap_open_;
}

FrameSource::ReadResult VideoCaptureSource::read(std::uint8_t* dst, FrameInfo* info) noexcept {
  try {
    if (kind_ == Kind::kStream && broken_since_ns_ != 0) {
      // Reconnect only to a writer that is there now: open(2) on a FIFO blocks without one.
      if (fifo_writer(hold_fd_) == FifoWriter::kConnected && open_stream()) {
        broken_since_ns_ = 0;
        reopens_.fetch_add(1, std::memory_order_relaxed);
      } else {
        drain_dead_writer(hold_fd_);
        if (monotonic_ns() - broken_since_ns_ > reconnect_ns_) return ReadResult::kEnd;
        std::this_thread::sleep_for(std::chrono::milliseconds(2));
        return ReadResult::kRetry;
      }
    }
    // A pipe carries no capture time, so a stream frame is stamped when its first bytes
    // arrive: read() waits for them (poll) when the pipe is empty. Not when the decoder hands
    // the frame over: on a loaded machine the read, the demuxer and the colour conversion can
    // take a good part of a frame period, and a stamp that late could lie nearer the next
    // frame's frame-sync pulse than its own. Bytes already waiting arrived at some time since
    // the previous read() returned; the frame is used only if that window is short
    // (kStreamArrivalWindowNs), else it waited in a backlog (at open, or when the daemon fell
    // behind) and is dropped as stale_in_pipe, not mis-stamped.
    bool stale = false;
    TimeNs arrival_ns = -1;
    if (kind_ == Kind::kStream) {
      int pending = 0;
      const TimeNs asked_ns = monotonic_ns();
      if (::ioctl(hold_fd_, FIONREAD, &pending) != 0) {
        stale = true;
      } else if (pending == 0 && static_cast<long>(width_) * height_ >= kMinPolledFrameBytes) {
        pollfd p{hold_fd_, POLLIN, 0};
        const int ready = ::poll(&p, 1, 100);
        // Nothing yet: the grabber asks again (a stop request is seen in between), so a frame
        // after a silence is still stamped by its first bytes, never at hand-over.
        if (ready == 0) return ReadResult::kRetry;
        if (ready > 0 && (p.revents & POLLIN)) arrival_ns = monotonic_ns();
      } else {
        stale = frame_waited_in_pipe(asked_ns, last_read_ns_, next_is_backlog_,
                                     static_cast<std::size_t>(pending),
                                     static_cast<std::size_t>(width_) * height_);
        arrival_ns = asked_ns;
      }
    }
    if (!cap_.read(frame_)) {
      if (kind_ == Kind::kStream) {
        // The writer went away (end of its stream, or gone mid-frame): a break, not the end.
        broken_since_ns_ = monotonic_ns();
        breaks_.fetch_add(1, std::memory_order_relaxed);
        cap_.release();
        cap_open_ = false;
        return ReadResult::kRetry;
      }
      if (kind_ == Kind::kDevice && ++consecutive_failures_ < 100) return ReadResult::kRetry;
      return ReadResult::kEnd;
    }
    consecutive_failures_ = 0;
    const TimeNs now = monotonic_ns();
    const double ms = cap_.get(cv::CAP_PROP_POS_MSEC);
    info->source_index = index_++;
    if (kind_ == Kind::kDevice) {
      const TimeNs drv = static_cast<TimeNs>(ms * 1e6);
      info->t_capture_ns = (std::isfinite(ms) && std::llabs(now - drv) < kNsPerSecond) ? drv : now;
    } else if (kind_ == Kind::kStream) {
      last_read_ns_ = now;
      // Bytes of the next frame here already: they arrived while this one was still being
      // read, at a time nobody saw, so the next frame is a backlog.
      int after = 0;
      next_is_backlog_ = ::ioctl(hold_fd_, FIONREAD, &after) != 0 || after > 0;
      // The bytes polled for are still in the pipe: this frame came out of FFmpeg's own
      // buffers (the packets its probe read at open keep, CI 2026-12-20: the first frame after
      // open took the next frame's pulse), not from them, so their arrival is not its own.
      if (arrival_ns >= 0 && next_is_backlog_) stale = true;
      info->t_capture_ns = arrival_ns >= 0 ? arrival_ns : now;
      if (stale) {
        stale_.fetch_add(1, std::memory_order_relaxed);
        info->reject = FrameReject::kStaleInPipe;
        return ReadResult::kRejected;
      }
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
