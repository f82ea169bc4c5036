// A FIFO video stream's frames carry no capture time, so VideoCaptureSource stamps each with the
// arrival of its first bytes, and drops (stale_in_pipe) a frame whose bytes were already waiting
// for an unknown time. The writer here is this test, byte by byte, so each case is exact: a frame
// that takes 40 ms to arrive in full is stamped at its start, not at its end (the hand-over stamp
// that, on a loaded machine, had a frame take the next frame-sync pulse), and a frame begun while
// the reader was busy is refused rather than stamped late.
// It runs in the wall-clock group (scripts/test): it sleeps, and its one bound on a stamp
// (within 15 ms of the first write, against 40 ms for a hand-over stamp) needs a reader that is
// scheduled when its poll wakes.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <sys/stat.h>
#include <unistd.h>

#include <atomic>
#include <filesystem>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "pipeline/runtime/clock.h"
#include "pipeline/sources/video_capture_source.h"
#include "pipeline/sources/y4m_pipe_source.h"

using namespace echosight;

namespace {

// Large enough for the polled stamp (kMinPolledFrameBytes, video_capture_source.h).
constexpr int kW = 640, kH = 480;
constexpr std::size_t kFrame = static_cast<std::size_t>(kW) * kH;

void write_all(int fd, const void* p, std::size_t n) {
  const char* c = static_cast<const char*>(p);
  while (n > 0) {
    const ssize_t w = ::write(fd, c, n);
    ASSERT_GT(w, 0) << "write to the FIFO failed";
    c += w;
    n -= static_cast<std::size_t>(w);
  }
}

void wait_for(const std::atomic<int>& stage, int at_least) {
  while (stage.load() < at_least) std::this_thread::sleep_for(std::chrono::microseconds(200));
}

// native: Y4mPipeSource (frames.stream_decoder = "y4m", the default); else VideoCaptureSource
// (FFmpeg). The frame written before the reader's first read waited in the pipe: FFmpeg's probe
// swallows it, the own reader reads it and refuses it as stale.
void frame_is_stamped_at_its_first_bytes(bool native) {
  const std::string dir = testing::TempDir() + "/video_stream_arrival" + (native ? "_y4m" : "");
  std::filesystem::create_directories(dir);
  const std::string fifo = dir + "/stream.y4m";
  std::filesystem::remove(fifo);
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);

  std::vector<std::uint8_t> picture(kFrame);
  for (std::size_t i = 0; i < kFrame; ++i) picture[i] = static_cast<std::uint8_t>(i * 7);
  std::atomic<int> stage{0};
  TimeNs frame0_start = 0, frame1_start = 0;
  std::thread writer([&] {
    const int fd = ::open(fifo.c_str(), O_WRONLY | O_CLOEXEC);  // waits for the reader
    ASSERT_GE(fd, 0);
    const std::string header =
        "YUV4MPEG2 W" + std::to_string(kW) + " H" + std::to_string(kH) + " F30:1 Ip A1:1 Cmono\n";
    write_all(fd, header.data(), header.size());
    // FFmpeg's stream probe at open needs a frame, and consumes it (OpenCV never returns it).
    write_all(fd, "FRAME\n", 6);
    write_all(fd, picture.data(), kFrame);
    wait_for(stage, 1);  // the reader is open and waiting in read()
    std::this_thread::sleep_for(std::chrono::milliseconds(30));
    // Frame 0 (the first the reader gets), slowly: its first half, then 40 ms later the rest.
    frame0_start = monotonic_ns();
    write_all(fd, "FRAME\n", 6);
    write_all(fd, picture.data(), kFrame / 2);
    std::this_thread::sleep_for(std::chrono::milliseconds(40));
    write_all(fd, picture.data() + kFrame / 2, kFrame - kFrame / 2);
    wait_for(stage, 2);  // frame 0 was read
    // Frame 1 begins at once, while the reader is busy for 20 ms; the rest comes after it asks.
    frame1_start = monotonic_ns();
    write_all(fd, "FRAME\n", 6);
    write_all(fd, picture.data(), kFrame / 10);
    wait_for(stage, 3);  // the reader asked for frame 1
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
    write_all(fd, picture.data() + kFrame / 10, kFrame - kFrame / 10);
    wait_for(stage, 4);
    // Frame 2 on time: it arrives while the reader waits for it.
    std::this_thread::sleep_for(std::chrono::milliseconds(30));
    write_all(fd, "FRAME\n", 6);
    write_all(fd, picture.data(), kFrame);
    wait_for(stage, 5);
    ::close(fd);
  });

  std::unique_ptr<FrameSource> source;
  if (native)
    source = std::make_unique<Y4mPipeSource>(fifo, kW, kH);
  else
    source = std::make_unique<VideoCaptureSource>(fifo, kW, kH);
  FrameSource& src = *source;
  ASSERT_STREQ(src.name(), "video_stream");
  std::vector<std::uint8_t> img(kFrame);
  FrameInfo info;
  FrameSource::ReadResult r;
  stage = 1;
  if (native) {
    do {
      r = src.read(img.data(), &info);
    } while (r == FrameSource::ReadResult::kRetry);
    ASSERT_EQ(r, FrameSource::ReadResult::kRejected) << "the frame waiting at open";
    EXPECT_EQ(info.reject, FrameReject::kStaleInPipe);
  }

  // The stamp is the first bytes' arrival: within 15 ms of frame0_start (the hand-over, 40 ms
  // later at least, would fail).
  do {
    r = src.read(img.data(), &info);
  } while (r == FrameSource::ReadResult::kRetry);
  const TimeNs returned0 = monotonic_ns();
  ASSERT_EQ(r, FrameSource::ReadResult::kFrame);
  EXPECT_EQ(img, picture);
  EXPECT_GE(info.t_capture_ns, frame0_start);
  EXPECT_LT(info.t_capture_ns - frame0_start, 15'000'000) << "stamped late: at the hand-over?";
  EXPECT_GE(returned0 - frame0_start, 40'000'000);
  stage = 2;

  // Frame 1's first bytes waited while the reader was busy: arrival unknown, so refused.
  std::this_thread::sleep_for(std::chrono::milliseconds(20));
  stage = 3;
  do {
    r = src.read(img.data(), &info);
  } while (r == FrameSource::ReadResult::kRetry);
  EXPECT_EQ(r, FrameSource::ReadResult::kRejected);
  EXPECT_EQ(info.reject, FrameReject::kStaleInPipe);
  stage = 4;

  // Frame 2, waited for: used, stamped after the busy spell ended.
  do {
    r = src.read(img.data(), &info);
  } while (r == FrameSource::ReadResult::kRetry);
  EXPECT_EQ(r, FrameSource::ReadResult::kFrame);
  EXPECT_GT(info.t_capture_ns, frame1_start);
  stage = 5;
  writer.join();

  bool counted = false;
  for (const auto& [name, value] : src.source_counters())
    if (name == "stream_stale_frames") counted = value == (native ? 2u : 1u);
  EXPECT_TRUE(counted) << "the refused frames are counted as stream_stale_frames";
}

}  // namespace

TEST(VideoStreamArrival, AFrameIsStampedAtItsFirstBytesAndABacklogIsRefused) {
  frame_is_stamped_at_its_first_bytes(/*native=*/true);
}

TEST(VideoStreamArrival, TheFfmpegDecoderStampsTheSameWay) {
  frame_is_stamped_at_its_first_bytes(/*native=*/false);
}
