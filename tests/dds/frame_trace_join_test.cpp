// FrameTraceJoin pairs a frame batch with its stage stamps by capture time (the topics share no
// key): exact pairs, a batch whose trace was lost, a trace whose batch was lost, a tolerance.
#include "pipeline/headset/frame_trace_join.h"

#include <gtest/gtest.h>

using namespace echosight;
using namespace echosight::headset;

namespace {
TraceStamps trace_at(TimeNs capture, std::uint64_t seq) {
  TraceStamps t;
  t.frame_seq = seq;
  t.capture_ns = capture;
  t.grabbed_ns = capture + 1'000'000;
  t.synced_ns = capture + 3'000'000;
  t.echoed_ns = capture + 3'500'000;
  t.projected_ns = capture + 3'600'000;
  t.hashed_ns = capture + 3'700'000;
  t.write_ns = capture + 4'000'000;
  t.points = 100;
  return t;
}
constexpr TimeNs kPeriod = 33'333'333;
}  // namespace

TEST(FrameTraceJoin, PairsByCaptureTimeAndCountsTheLoneOnes) {
  FrameTraceJoin j(2'000'000);
  // Frames 0..5; the batch of frame 2 is lost, the trace of frame 4 is lost; the batches'
  // capture stamps (converted from wall time) are off by up to 0.5 ms.
  for (int i = 0; i < 6; ++i) {
    const TimeNs cap = 1'000'000'000 + i * kPeriod;
    if (i != 4) j.add_trace(trace_at(cap, static_cast<std::uint64_t>(i)));
    if (i != 2) j.add_batch(cap + (i % 2 ? 500'000 : -300'000), cap + 4'200'000);
  }
  // Frame 5 arrives complete; frames 0, 1, 3 pair; frame 5 pairs; 2 and 4 are lone.
  const std::vector<JoinedFrame> got = j.take_joined();
  ASSERT_EQ(got.size(), 4u);
  const std::uint64_t seqs[] = {0, 1, 3, 5};
  for (std::size_t k = 0; k < got.size(); ++k) EXPECT_EQ(got[k].trace.frame_seq, seqs[k]);
  EXPECT_EQ(j.joined(), 4u);
  EXPECT_EQ(j.traces_without_batch(), 1u);   // frame 2
  EXPECT_EQ(j.batches_without_trace(), 1u);  // frame 4
  EXPECT_EQ(j.pending(), 0u);
  EXPECT_TRUE(j.take_joined().empty()) << "taken once";

  TimeNs legs[kLegCount];
  leg_durations(got[0], legs);
  const TimeNs want[kLegCount] = {1'000'000, 2'000'000, 500'000, 100'000,
                                  100'000,   300'000,   200'000};
  for (int i = 0; i < kLegCount; ++i) EXPECT_EQ(legs[i], want[i]) << kLegNames[i];
}

TEST(FrameTraceJoin, OutsideTheToleranceNothingPairs) {
  FrameTraceJoin j(1'000'000);
  j.add_trace(trace_at(1'000'000'000, 0));
  j.add_batch(1'000'000'000 + 1'500'000, 1'010'000'000);  // 1.5 ms off: not the same frame
  EXPECT_EQ(j.joined(), 0u);
  EXPECT_EQ(j.traces_without_batch(), 1u);
  EXPECT_EQ(j.pending(), 1u) << "the batch waits for a later trace";
}

TEST(FrameTraceJoin, WithoutATraceTopicTheBatchesDoNotPileUp) {
  FrameTraceJoin j;
  for (std::size_t i = 0; i < FrameTraceJoin::kMaxWaiting + 10; ++i)
    j.add_batch(static_cast<TimeNs>(i) * kPeriod, static_cast<TimeNs>(i) * kPeriod + 1);
  EXPECT_EQ(j.pending(), FrameTraceJoin::kMaxWaiting);
  EXPECT_EQ(j.batches_without_trace(), 10u);
}
