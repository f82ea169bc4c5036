// A FIFO video stream's frames carry no capture time, so the stream readers (Y4mPipeSource, and
// VideoCaptureSource with FFmpeg) stamp each with the arrival of its first bytes, and drop
// (stale_in_pipe) a frame whose bytes were already waiting for an unknown time. The writer here
// is this test, so each case is exact: a frame whose second half is written only after the
// reader has taken the first is stamped before that second write (at its start, not at the
// hand-over stamp that, on a loaded machine, had a frame take the next frame-sync pulse), and a
// frame begun while the reader slept 20 ms is refused rather than stamped late. The writer
// waits for the reader to block on the empty pipe (tests/unit/blocked_reader.h) instead of
// sleeping, so the order of events holds however loaded the machine is.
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
#include "tests/unit/blocked_reader.h"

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
  std::atomic<bool> probe_started{false};
  TimeNs frame0_start = 0, frame0_rest = 0, frame1_start = 0;
  const pid_t reader = test::this_thread_id();
  std::thread writer([&] {
    const int fd = ::open(fifo.c_str(), O_WRONLY | O_CLOEXEC);  // waits for the reader
    ASSERT_GE(fd, 0);
    const std::string header =
        "YUV4MPEG2 W" + std::to_string(kW) + " H" + std::to_string(kH) + " F30:1 Ip A1:1 Cmono\n";
    write_all(fd, header.data(), header.size());
    // FFmpeg's stream probe at open needs a frame, and consumes it (OpenCV never returns it).
    write_all(fd, "FRAME\n", 6);
    write_all(fd, picture.data(), 16384);
    probe_started = true;  // its first bytes are in the pipe before the reader's first read
    write_all(fd, picture.data() + 16384, kFrame - 16384);
    wait_for(stage, 1);  // the reader is open and reads
    // Frame 0 (the first the reader gets), in two parts: the first once the reader waits for
    // it, the rest only once the reader has taken the first part and waits again.
    test::wait_until_reader_waits(reader, fd);
    frame0_start = monotonic_ns();
    write_all(fd, "FRAME\n", 6);
    write_all(fd, picture.data(), kFrame / 2);
    test::wait_until_reader_waits(reader, fd);
    frame0_rest = monotonic_ns();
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
    test::wait_until_reader_waits(reader, fd);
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
  while (!probe_started) std::this_thread::sleep_for(std::chrono::microseconds(200));
  stage = 1;
  if (native) {
    do {
      r = src.read(img.data(), &info);
    } while (r == FrameSource::ReadResult::kRetry);
    ASSERT_EQ(r, FrameSource::ReadResult::kRejected) << "the frame waiting at open";
    EXPECT_EQ(info.reject, FrameReject::kStaleInPipe);
  }

  // The stamp is the first bytes' arrival: before the second half was written (the hand-over
  // would be after it).
  do {
    r = src.read(img.data(), &info);
  } while (r == FrameSource::ReadResult::kRetry);
  const TimeNs returned0 = monotonic_ns();
  ASSERT_EQ(r, FrameSource::ReadResult::kFrame);
  EXPECT_EQ(img, picture);
  EXPECT_GE(info.t_capture_ns, frame0_start);
  EXPECT_LT(info.t_capture_ns, frame0_rest) << "stamped late: at the hand-over?";
  EXPECT_GT(returned0, frame0_rest);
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
