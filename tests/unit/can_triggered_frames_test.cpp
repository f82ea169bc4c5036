// TriggeredFrameSource: frames take their pulse's time; a frame whose pulse is missing is
// stamped from the latest pulse, so its stamp stays before its successor's real one even when
// the first pulse was mapped with a badly settled clock estimate. PulseMatchedFrameSource: a
// live capture's frames, which carry no number, take the pulse they arrived after, or none.
#include <gtest/gtest.h>

#include <atomic>
#include <memory>
#include <thread>

#include "firmware_bridge/host/pulse_matched_frame_source.h"
#include "firmware_bridge/host/trigger_table.h"
#include "firmware_bridge/host/triggered_frame_source.h"

namespace echosight::can {
namespace {

class CountingFrames final : public FrameSource {
 public:
  const char* name() const override { return "counting"; }
  int width() const override { return 2; }
  int height() const override { return 1; }
  ReadResult read(std::uint8_t* dst, FrameInfo* info) noexcept override {
    dst[0] = dst[1] = static_cast<std::uint8_t>(n_);
    info->source_index = n_++;
    return ReadResult::kFrame;
  }

 private:
  std::uint64_t n_ = 0;
};

constexpr TimeNs kPeriod = 33'333'333;  // 30 frames/s

TEST(CanTriggeredFrames, FramesTakeTheirPulseTime) {
  auto table = std::make_shared<TriggerTable>();
  for (std::uint64_t k = 0; k < 3; ++k) table->put(k, 1'000'000'000 + k * kPeriod);
  TriggeredFrameSource src(std::make_unique<CountingFrames>(), table, 30.0, /*live=*/false);
  std::uint8_t buf[2];
  for (std::uint64_t k = 0; k < 3; ++k) {
    FrameInfo info;
    ASSERT_EQ(src.read(buf, &info), FrameSource::ReadResult::kFrame);
    EXPECT_EQ(info.t_capture_ns, static_cast<TimeNs>(1'000'000'000 + k * kPeriod));
  }
  EXPECT_EQ(src.triggered(), 3u);
  EXPECT_EQ(src.untriggered(), 0u);
}

TEST(CanTriggeredFrames, MissingPulseIsExtrapolatedFromTheLatestNotTheFirst) {
  auto table = std::make_shared<TriggerTable>();
  // Pulse 0 was mapped 50 ms late (the clock estimate had one sample); 1..4 are right.
  const TimeNs base = 2'000'000'000;
  table->put(0, base + 50'000'000);
  for (std::uint64_t k = 1; k < 5; ++k) table->put(k, base + k * kPeriod);
  TriggeredFrameSource src(std::make_unique<CountingFrames>(), table, 30.0, /*live=*/false);
  std::uint8_t buf[2];
  FrameInfo info;
  for (int k = 0; k < 5; ++k) ASSERT_EQ(src.read(buf, &info), FrameSource::ReadResult::kFrame);
  // Frame 5's pulse is lost; pulse 6 arrives before the frame 6 is read.
  ASSERT_EQ(src.read(buf, &info), FrameSource::ReadResult::kFrame);
  const TimeNs t5 = info.t_capture_ns;
  EXPECT_EQ(t5, base + 5 * kPeriod);  // from pulse 4, not base + 50 ms + 5 periods
  table->put(6, base + 6 * kPeriod);
  ASSERT_EQ(src.read(buf, &info), FrameSource::ReadResult::kFrame);
  EXPECT_GT(info.t_capture_ns, t5) << "the late frame's stamp must precede its successor's";
  EXPECT_EQ(src.untriggered(), 1u);
  EXPECT_EQ(src.triggered(), 6u);
}

TEST(CanTriggeredFrames, LatestIsTheLastPut) {
  TriggerTable t;
  std::uint64_t c;
  TimeNs ns;
  EXPECT_FALSE(t.latest(&c, &ns));
  t.put(7, 70);
  t.put(8, 80);
  ASSERT_TRUE(t.latest(&c, &ns));
  EXPECT_EQ(c, 8u);
  EXPECT_EQ(ns, 80);
}

// One writer laps the ring over and over while a reader asks for the latest few counters:
// every hit must carry the time written with that counter (a torn slot would pair one counter
// with another's time). Under ThreadSanitizer this also checks the orders the table relies on.
TEST(CanTriggeredFrames, ConcurrentReaderNeverSeesATornSlot) {
  auto table = std::make_unique<TriggerTable>();
  std::atomic<bool> stop{false};
  std::atomic<std::uint64_t> written{0};
  std::thread writer([&] {
    std::uint64_t c = 0;
    for (; !stop.load(std::memory_order_acquire); ++c)
      table->put(c, static_cast<TimeNs>(c * 10 + 3));
    written.store(c, std::memory_order_release);
  });
  std::uint64_t hits = 0, torn = 0, c = 0;
  TimeNs t;
  while (!table->latest(&c, &t)) std::this_thread::yield();
  for (int i = 0; i < 200'000; ++i) {
    if (!table->latest(&c, &t)) continue;
    for (std::uint64_t d = 0; d < 4 && d <= c; ++d) {
      const std::uint64_t k = c - d;
      TimeNs tk;
      if (!table->get(k, &tk)) continue;
      ++hits;
      if (tk != static_cast<TimeNs>(k * 10 + 3)) ++torn;
    }
  }
  stop.store(true, std::memory_order_release);
  writer.join();
  EXPECT_EQ(torn, 0u) << "of " << hits << " hits";
  EXPECT_GT(hits, 1000u);
  EXPECT_GT(written.load(), std::uint64_t{TriggerTable::kSlots}) << "the writer must lap the ring";
}

}  // namespace
}  // namespace echosight::can

namespace echosight::can {
namespace {

TEST(CanTriggeredFrames, NearestPulseByTime) {
  TriggerTable t;
  std::uint64_t c = 0;
  TimeNs ns = 0;
  EXPECT_FALSE(t.nearest(100, 8, &c, &ns));
  for (std::uint64_t k = 0; k < 20; ++k) t.put(k, static_cast<TimeNs>(k) * 1000);
  ASSERT_TRUE(t.nearest(5400, 64, &c, &ns));
  EXPECT_EQ(c, 5u);
  ASSERT_TRUE(t.nearest(5600, 64, &c, &ns));
  EXPECT_EQ(c, 6u);
  ASSERT_TRUE(t.nearest(1'000'000, 64, &c, &ns));  // after the last: the last
  EXPECT_EQ(c, 19u);
  ASSERT_TRUE(t.nearest(-50, 64, &c, &ns));  // before the first within the depth
  EXPECT_EQ(c, 0u);
  ASSERT_TRUE(t.nearest(-50, 4, &c, &ns));  // only the last 4 are looked at
  EXPECT_EQ(c, 16u);
}

// Frames that arrive at the times given, as a live capture delivers them.
class ArrivingFrames final : public FrameSource {
 public:
  explicit ArrivingFrames(std::vector<TimeNs> arrivals) : arrivals_(std::move(arrivals)) {}
  const char* name() const override { return "arriving"; }
  int width() const override { return 1; }
  int height() const override { return 1; }
  bool is_live() const override { return true; }
  ReadResult read(std::uint8_t* dst, FrameInfo* info) noexcept override {
    if (next_ >= arrivals_.size()) return ReadResult::kEnd;
    dst[0] = 0;
    info->t_capture_ns = arrivals_[next_++];
    return ReadResult::kFrame;
  }

 private:
  std::vector<TimeNs> arrivals_;
  std::size_t next_ = 0;
};

std::uint64_t source_counter(const FrameSource& s, const std::string& name) {
  for (const auto& [n, v] : s.source_counters())
    if (n == name) return v;
  return ~0ULL;
}

TEST(CanTriggeredFrames, LiveFramesTakeThePulseTheyArriveAfter) {
  // Pulses a second ago, so every window has closed and read() never waits.
  const TimeNs base = monotonic_ns() - kNsPerSecond;
  auto table = std::make_shared<TriggerTable>();
  for (std::uint64_t k = 0; k < 12; ++k) table->put(k, base + static_cast<TimeNs>(k) * kPeriod);
  const TimeNs lat = 5'000'000;  // the configured capture latency
  auto at = [&](std::uint64_t k, TimeNs extra) {
    return base + static_cast<TimeNs>(k) * kPeriod + lat + extra;
  };
  std::vector<TimeNs> arrivals = {
      at(0, 1'000'000),   at(1, -2'000'000), at(2, 3'000'000),
      at(2, kPeriod / 2),  // frame 2 again, half a period later: no pulse of its own
      at(4, 0),            // frame 3 never came: pulse 3 is left without a frame
      at(5, kPeriod / 3),  // held up a third of a period: too far from any pulse
      at(6, 100'000),      // pulse 5 was left too
      at(6, 200'000)};     // a repeat that arrives right at the taken pulse
  PulseMatchedFrameSource src(std::make_unique<ArrivingFrames>(arrivals), table, lat * 1e-9);
  EXPECT_TRUE(src.is_live());
  std::uint8_t px;
  FrameInfo info;
  std::vector<TimeNs> stamps;
  int refused = 0;
  for (;;) {
    info = FrameInfo{};
    const FrameSource::ReadResult r = src.read(&px, &info);
    if (r == FrameSource::ReadResult::kEnd) break;
    if (r == FrameSource::ReadResult::kRejected) {
      EXPECT_EQ(info.reject, FrameReject::kNoFrameSync);
      ++refused;
      continue;
    }
    ASSERT_EQ(r, FrameSource::ReadResult::kFrame);
    stamps.push_back(info.t_capture_ns);
  }
  const std::vector<TimeNs> want = {base, base + kPeriod, base + 2 * kPeriod, base + 4 * kPeriod,
                                    base + 6 * kPeriod};
  EXPECT_EQ(stamps, want);  // each frame stamped with its own pulse's time, exactly
  EXPECT_EQ(refused, 3);
  EXPECT_EQ(source_counter(src, "matched"), 5u);
  EXPECT_EQ(source_counter(src, "repeated_frame_sync"), 1u);
  EXPECT_EQ(source_counter(src, "no_pulse_near"), 2u);
  EXPECT_EQ(source_counter(src, "pulses_without_frame"), 2u);
}

TEST(CanTriggeredFrames, LiveFramesWithASilentBridgeAreRefused) {
  auto table = std::make_shared<TriggerTable>();  // no pulse at all
  const TimeNs past = monotonic_ns() - kNsPerSecond;
  PulseMatchedFrameSource src(std::make_unique<ArrivingFrames>(std::vector<TimeNs>{past}), table,
                              0.005);
  std::uint8_t px;
  FrameInfo info;
  EXPECT_EQ(src.read(&px, &info), FrameSource::ReadResult::kRejected);
  EXPECT_EQ(info.reject, FrameReject::kNoFrameSync);
  EXPECT_EQ(source_counter(src, "no_pulse_near"), 1u);
}

}  // namespace
}  // namespace echosight::can
