// FrameRenderAhead (echosight-sim-video's render thread): frames come out whole, in the source's
// order, rejected ones counted as such, the end seen by every later call; a consumer slower than
// the renderer holds it back at `depth` frames (no frame is overwritten while it is being sent);
// stop() ends a renderer waiting for a buffer. Runs under ThreadSanitizer too.
#include "pipeline/tools/frame_render_ahead.h"

#include <gtest/gtest.h>

#include <atomic>
#include <thread>

using namespace echosight;

namespace {

// Frame k: every byte k mod 251, stamped k ms; every 5th frame rejected; kFrames in all.
class CountingSource final : public FrameSource {
 public:
  static constexpr int kW = 64, kH = 48;
  static constexpr std::uint64_t kFrames = 60;
  const char* name() const override { return "counting"; }
  int width() const override { return kW; }
  int height() const override { return kH; }
  ReadResult read(std::uint8_t* dst, FrameInfo* info) noexcept override {
    const std::uint64_t k = next_++;
    if (k >= kFrames) return ReadResult::kEnd;
    info->source_index = k;
    info->t_capture_ns = static_cast<TimeNs>(k) * 1'000'000;
    reads_.fetch_add(1);
    if (k % 5 == 4) {
      info->reject = FrameReject::kCorrupt;
      return ReadResult::kRejected;
    }
    for (int i = 0; i < kW * kH; ++i) dst[i] = static_cast<std::uint8_t>(k % 251);
    return ReadResult::kFrame;
  }
  std::uint64_t reads() const { return reads_.load(); }

 private:
  std::uint64_t next_ = 0;
  std::atomic<std::uint64_t> reads_{0};
};

}  // namespace

TEST(FrameRenderAhead, FramesComeOutWholeInOrderAndTheEndStays) {
  CountingSource src;
  FrameRenderAhead ahead(src, 4);
  ahead.start();
  std::uint64_t frames = 0, rejected = 0, expect = 0;
  for (;;) {
    ahead.release();
    const std::uint8_t* img = nullptr;
    FrameInfo info;
    const FrameSource::ReadResult r = ahead.next(&img, &info, 1'000'000'000);
    if (r == FrameSource::ReadResult::kEnd) break;
    ASSERT_NE(r, FrameSource::ReadResult::kRetry) << "the renderer stalled for 1 s";
    ASSERT_EQ(info.source_index, expect) << "out of order";
    EXPECT_EQ(info.t_capture_ns, static_cast<TimeNs>(expect) * 1'000'000);
    if (r == FrameSource::ReadResult::kRejected) {
      EXPECT_EQ(info.reject, FrameReject::kCorrupt);
      ++rejected;
    } else {
      ASSERT_EQ(r, FrameSource::ReadResult::kFrame);
      for (int i = 0; i < CountingSource::kW * CountingSource::kH; ++i)
        ASSERT_EQ(img[i], expect % 251) << "frame " << expect << " byte " << i;
      ++frames;
    }
    ++expect;
  }
  EXPECT_EQ(frames, 48u);
  EXPECT_EQ(rejected, 12u);
  const std::uint8_t* img = nullptr;
  FrameInfo info;
  EXPECT_EQ(ahead.next(&img, &info, 0), FrameSource::ReadResult::kEnd) << "the end stays";
  EXPECT_LE(ahead.high_water(), 4u);  // the ready ring holds at most depth entries
}

TEST(FrameRenderAhead, ASlowConsumerHoldsTheRendererAtDepthAndStopEndsIt) {
  CountingSource src;
  FrameRenderAhead ahead(src, 4);
  ahead.start();
  const std::uint8_t* img = nullptr;
  FrameInfo info;
  // Hold the first frame (not released) and let the renderer run: it fills the other three
  // buffers, and with rejected frames (no buffer) in between reads at most a few more.
  ASSERT_EQ(ahead.next(&img, &info, 1'000'000'000), FrameSource::ReadResult::kFrame);
  const std::uint8_t* held = img;
  std::this_thread::sleep_for(std::chrono::milliseconds(100));
  EXPECT_LE(src.reads(), 6u) << "the renderer ran past its buffers";
  EXPECT_GE(src.reads(), 4u) << "the renderer did not fill its buffers";
  for (int i = 0; i < CountingSource::kW * CountingSource::kH; ++i)
    ASSERT_EQ(held[i], 0) << "the frame being sent was overwritten";
  ahead.stop();  // the renderer waits for a buffer: stop must still end it
}
