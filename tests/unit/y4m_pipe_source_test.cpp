// Y4mPipeSource, the daemon's own YUV4MPEG2 reader for a live stream on a FIFO. The writer here
// is the test, and it writes each frame only once the reader is blocked waiting for it
// (tests/unit/blocked_reader.h), so every frame's arrival is seen and no case depends on how
// fast the machine is.
#include "pipeline/sources/y4m_pipe_source.h"

#include <fcntl.h>
#include <gtest/gtest.h>
#include <sys/ioctl.h>
#include <sys/stat.h>
#include <sys/syscall.h>
#include <unistd.h>

#include <atomic>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <string>
#include <thread>
#include <vector>

#include "tests/unit/blocked_reader.h"

using namespace echosight;

// Named: the unity build puts this file beside others with helpers of the same names.
namespace y4m_pipe_test {
namespace {

std::string make_fifo(const std::string& name) {
  const std::string dir = testing::TempDir() + "/y4m_pipe_source";
  std::filesystem::create_directories(dir);
  const std::string fifo = dir + "/" + name;
  std::filesystem::remove(fifo);
  EXPECT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
  return fifo;
}

void write_all(int fd, const void* p, std::size_t n) {
  const char* c = static_cast<const char*>(p);
  while (n > 0) {
    const ssize_t w = ::write(fd, c, n);
    if (w <= 0) return;  // the reader went away: the test's expectations say what failed
    c += w;
    n -= static_cast<std::size_t>(w);
  }
}
void write_all(int fd, const std::string& s) { write_all(fd, s.data(), s.size()); }

std::vector<std::uint8_t> picture(std::size_t n, int seed) {
  std::vector<std::uint8_t> p(n);
  for (std::size_t i = 0; i < n; ++i) p[i] = static_cast<std::uint8_t>(i * 7 + seed * 31);
  return p;
}

// Reads until a result other than kRetry (at most ~10 s of retries).
FrameSource::ReadResult read_one(FrameSource& s, std::vector<std::uint8_t>* img, FrameInfo* info) {
  FrameSource::ReadResult r = FrameSource::ReadResult::kRetry;
  for (int i = 0; i < 1000 && r == FrameSource::ReadResult::kRetry; ++i)
    r = s.read(img->data(), info);
  return r;
}

std::uint64_t counter(const FrameSource& s, const std::string& name) {
  for (const auto& [n, v] : s.source_counters())
    if (n == name) return v;
  return ~0ull;
}

}  // namespace

TEST(Y4mStreamHeader, LayoutsFromTheColourSpace) {
  struct Case {
    const char* line;
    int w, h;
    std::size_t chroma;
  };
  for (const Case& c : {Case{"YUV4MPEG2 W820 H616 F30:1 Ip A1:1 Cmono", 820, 616, 0},
                        Case{"YUV4MPEG2 W65 H49 F25:1", 65, 49, 2 * 33 * 25},  // 420jpeg default
                        Case{"YUV4MPEG2 W64 H48 C420mpeg2 XYSCSS=420MPEG2", 64, 48, 2 * 32 * 24},
                        Case{"YUV4MPEG2 W63 H10 C422", 63, 10, 2 * 32 * 10},
                        Case{"YUV4MPEG2 W10 H10 C411", 10, 10, 2 * 3 * 10},
                        Case{"YUV4MPEG2 W8 H4 C444alpha", 8, 4, 3 * 8 * 4}}) {
    Y4mStreamHeader h;
    char why[200] = "";
    ASSERT_TRUE(Y4mStreamHeader::parse(c.line, std::strlen(c.line), &h, why, sizeof why))
        << c.line << ": " << why;
    EXPECT_EQ(h.width, c.w) << c.line;
    EXPECT_EQ(h.height, c.h) << c.line;
    EXPECT_EQ(h.luma_bytes, static_cast<std::size_t>(c.w) * c.h) << c.line;
    EXPECT_EQ(h.chroma_bytes, c.chroma) << c.line;
  }
  struct Bad {
    const char* line;
    const char* says;
  };
  for (const Bad& b : {Bad{"YUV4MPEG2 W820 H616 Cmono16", "Cmono16 is not an 8-bit one"},
                       Bad{"YUV4MPEG2 W0 H616", "bad frame width \"W0\""},
                       Bad{"YUV4MPEG2 W820 H99999999", "bad frame height"},
                       Bad{"YUV4MPEG2 W8x H4", "bad frame width \"W8x\""},
                       Bad{"YUV4MPEG2 F30:1", "gives no W and H"},
                       Bad{"YUV4MPEG2X W8 H4", "not a YUV4MPEG2 stream header"},
                       Bad{"FRAME", "not a YUV4MPEG2 stream header"}}) {
    Y4mStreamHeader h;
    char why[200] = "";
    EXPECT_FALSE(Y4mStreamHeader::parse(b.line, std::strlen(b.line), &h, why, sizeof why))
        << b.line;
    EXPECT_NE(std::string(why).find(b.says), std::string::npos) << b.line << " -> " << why;
  }
}

// Mono, 4:2:0 at an odd size and 4:4:4 with alpha: the luma reaches the slot, the chroma (0xEE)
// is dropped; a frame written in two parts while the reader waits is resumed and whole.
TEST(Y4mPipeSource, ReadsTheLumaOfEveryLayoutAndResumesAFrameInParts) {
  struct Case {
    const char* colour;
    int w, h;
    std::size_t chroma;
  };
  for (const Case& c : {Case{"mono", 32, 16, 0}, Case{"420jpeg", 65, 49, 2 * 33 * 25},
                        Case{"444alpha", 24, 8, 3 * 24 * 8}}) {
    SCOPED_TRACE(c.colour);
    const std::string fifo = make_fifo(std::string("layout_") + c.colour + ".y4m");
    const std::size_t luma = static_cast<std::size_t>(c.w) * c.h;
    const pid_t reader = test::this_thread_id();
    std::thread writer([&] {
      const int fd = ::open(fifo.c_str(), O_WRONLY | O_CLOEXEC);
      write_all(fd, "YUV4MPEG2 W" + std::to_string(c.w) + " H" + std::to_string(c.h) +
                        " F30:1 Ip A1:1 C" + c.colour + "\n");
      const std::vector<std::uint8_t> chroma(c.chroma, 0xEE);
      for (int k = 0; k < 3; ++k) {
        const auto y = picture(luma, k);
        test::wait_until_reader_waits(reader, fd);
        write_all(fd, "FRAME\n");
        write_all(fd, y.data(), luma / 2);
        test::wait_until_reader_waits(reader, fd);  // the reader waits in the middle of the frame
        write_all(fd, y.data() + luma / 2, luma - luma / 2);
        write_all(fd, chroma.data(), chroma.size());
      }
      ::close(fd);
    });
    Y4mPipeSource src(fifo, 0, 0);  // the stream's size
    EXPECT_EQ(src.width(), c.w);
    EXPECT_EQ(src.height(), c.h);
    std::vector<std::uint8_t> img(luma);
    FrameInfo info;
    TimeNs last = 0;
    for (int k = 0; k < 3; ++k) {
      ASSERT_EQ(read_one(src, &img, &info), FrameSource::ReadResult::kFrame) << k;
      EXPECT_EQ(img, picture(luma, k)) << k;
      EXPECT_EQ(info.source_index, static_cast<std::uint64_t>(k));
      EXPECT_GT(info.t_capture_ns, last);
      last = info.t_capture_ns;
    }
    writer.join();
    EXPECT_EQ(counter(src, "stream_stale_frames"), 0u);
    EXPECT_EQ(counter(src, "stream_bad_headers"), 0u);
  }
}

// A writer that dies mid-frame: the torn frame is dropped (a break), the next writer's stream
// header is read and its frames are used (a reopen); then a line that is no FRAME header is
// reported once, a frame of another size is read and refused, and the stream goes on.
TEST(Y4mPipeSource, ATornFrameABadHeaderAndAWrongSizeAreRefusedAndTheStreamGoesOn) {
  const std::string fifo = make_fifo("faults.y4m");
  constexpr int kW = 40, kH = 30;
  constexpr std::size_t kLuma = kW * kH;
  const std::string header = "YUV4MPEG2 W40 H30 F30:1 Cmono\n";
  const pid_t reader = test::this_thread_id();
  std::atomic<bool> first_gone{false};
  std::thread writer([&] {
    int fd = ::open(fifo.c_str(), O_WRONLY | O_CLOEXEC);
    write_all(fd, header);
    test::wait_until_reader_waits(reader, fd);
    write_all(fd, "FRAME\n");
    write_all(fd, picture(kLuma, 0).data(), kLuma / 3);  // torn
    ::close(fd);
    first_gone = true;
    // The reader sees the break, then the next writer.
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
    fd = ::open(fifo.c_str(), O_WRONLY | O_CLOEXEC);
    write_all(fd, header);
    test::wait_until_reader_waits(reader, fd);
    write_all(fd, "FRAME\n");
    write_all(fd, picture(kLuma, 1).data(), kLuma);
    test::wait_until_reader_waits(reader, fd);
    write_all(fd, "JUNK 1\n");
    test::wait_until_reader_waits(reader, fd);
    write_all(fd, "JUNK 2\n");
    test::wait_until_reader_waits(reader, fd);
    write_all(fd, "FRAME Ixyz\n");
    write_all(fd, picture(kLuma, 2).data(), kLuma);
    test::wait_until_reader_waits(reader, fd);
    // A new stream header of another size in place (a writer swapped unseen), one frame of it.
    write_all(fd, "YUV4MPEG2 W20 H10 Cmono\nFRAME\n");
    write_all(fd, picture(200, 3).data(), 200);
    test::wait_until_reader_waits(reader, fd);
    write_all(fd, header);
    test::wait_until_reader_waits(reader, fd);
    write_all(fd, "FRAME\n");
    write_all(fd, picture(kLuma, 4).data(), kLuma);
    ::close(fd);
  });
  Y4mPipeSource src(fifo, kW, kH, /*reconnect_s=*/1.0);
  std::vector<std::uint8_t> img(kLuma);
  FrameInfo info;
  ASSERT_EQ(read_one(src, &img, &info), FrameSource::ReadResult::kFrame);
  EXPECT_EQ(img, picture(kLuma, 1)) << "the torn frame is dropped, the next writer's used";
  EXPECT_TRUE(first_gone.load());
  EXPECT_EQ(counter(src, "stream_breaks"), 1u);
  EXPECT_EQ(counter(src, "stream_reopens"), 1u);

  ASSERT_EQ(read_one(src, &img, &info), FrameSource::ReadResult::kRejected);
  EXPECT_EQ(info.reject, FrameReject::kCorrupt) << "JUNK 1: reported";
  ASSERT_EQ(read_one(src, &img, &info), FrameSource::ReadResult::kFrame) << "JUNK 2: skipped";
  EXPECT_EQ(img, picture(kLuma, 2));
  EXPECT_EQ(counter(src, "stream_bad_headers"), 1u);

  ASSERT_EQ(read_one(src, &img, &info), FrameSource::ReadResult::kRejected);
  EXPECT_EQ(info.reject, FrameReject::kBadSize);
  ASSERT_EQ(read_one(src, &img, &info), FrameSource::ReadResult::kFrame);
  EXPECT_EQ(img, picture(kLuma, 4));
  writer.join();
  EXPECT_EQ(counter(src, "stream_reopens"), 3u) << "the writer, and two headers in place";
  EXPECT_EQ(counter(src, "stream_stale_frames"), 0u);
  // No writer any more: the source ends after reconnect_s (1 s here).
  FrameSource::ReadResult r;
  do {
    r = src.read(img.data(), &info);
  } while (r == FrameSource::ReadResult::kRetry);
  EXPECT_EQ(r, FrameSource::ReadResult::kEnd);
  EXPECT_EQ(counter(src, "stream_breaks"), 2u);
}

TEST(Y4mPipeSource, AStreamThatIsNotYuv4mpeg2OrNoWriterIsAClearError) {
  struct Case {
    const char* bytes;
    const char* says;
  };
  for (const Case& c :
       {Case{"\x1a\x45\xdf\xa3 matroska\n", "not a YUV4MPEG2 stream header (the stream begins"},
        Case{"YUV4MPEG2 W820 H616 Cmono16\n", "Cmono16 is not an 8-bit one"}}) {
    const std::string fifo = make_fifo("not_y4m.y4m");
    std::thread writer([&] {
      const int fd = ::open(fifo.c_str(), O_WRONLY | O_CLOEXEC);
      write_all(fd, c.bytes);
      std::this_thread::sleep_for(std::chrono::milliseconds(100));
      ::close(fd);
    });
    try {
      Y4mPipeSource src(fifo, 0, 0);
      ADD_FAILURE() << "accepted " << c.bytes;
    } catch (const std::runtime_error& e) {
      const std::string m = e.what();
      EXPECT_NE(m.find(fifo), std::string::npos) << m;
      EXPECT_NE(m.find(c.says), std::string::npos) << m;
      EXPECT_NE(m.find("frames.stream_decoder = \"ffmpeg\""), std::string::npos) << m;
    }
    writer.join();
  }
  const std::string fifo = make_fifo("nobody.y4m");
  try {
    Y4mPipeSource src(fifo, 0, 0, /*reconnect_s=*/0.2);
    ADD_FAILURE() << "opened with no writer";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("no video stream on the pipe within"), std::string::npos)
        << e.what();
  }
}

}  // namespace y4m_pipe_test
