// The links that carry results and status between threads without locks: SlotChannel (the
// worker -> publisher slots), InferenceResults on top of it, LatestValue (the status feed), and
// PipelineStatusMsg's stall rule. The threaded cases run under ThreadSanitizer too.
#include <gtest/gtest.h>

#include <atomic>
#include <thread>
#include <vector>

#include "pipeline/messages/inference_results.h"
#include "pipeline/messages/pipeline_status_msg.h"
#include "pipeline/runtime/latest_value.h"
#include "pipeline/runtime/slot_channel.h"

using namespace echosight;

namespace {

struct ChannelPayload {
  std::uint64_t seq = 0;
  std::vector<std::uint64_t> data;  // every element == seq when the slot is whole
};

struct StatusSample {
  std::uint64_t seq = 0;
  std::uint64_t copies[64] = {};  // every element == seq when the sample is whole
};

}  // namespace

TEST(SlotChannel, SlotsGoRoundInOrderAndAFullChannelRefusesWithoutWaiting) {
  SlotChannel<ChannelPayload> c(2);
  ChannelPayload* a = c.acquire();
  ASSERT_NE(a, nullptr);
  a->seq = 1;
  c.send();
  ChannelPayload* b = c.acquire();
  ASSERT_NE(b, nullptr);
  EXPECT_NE(a, b);
  b->seq = 2;
  c.send();
  EXPECT_EQ(c.acquire(), nullptr) << "both slots are with the consumer";
  const ChannelPayload* r = c.receive();
  ASSERT_NE(r, nullptr);
  EXPECT_EQ(r->seq, 1u);
  c.release();
  ChannelPayload* again = c.acquire();
  EXPECT_EQ(again, a) << "the released slot comes back";
  again->seq = 3;
  c.send();
  EXPECT_EQ(c.receive()->seq, 2u);
  c.release();
  EXPECT_EQ(c.receive()->seq, 3u);
  c.release();
  EXPECT_EQ(c.receive(), nullptr);
  EXPECT_FALSE(c.drained()) << "not closed yet";
  c.close();
  EXPECT_TRUE(c.drained());
}

TEST(SlotChannel, TwoThreadsHandOverWholeSlotsInOrder) {
  constexpr std::uint64_t kCount = 20000;
  SlotChannel<ChannelPayload> c(3);
  for (ChannelPayload& p : c.slots()) p.data.resize(256);
  std::uint64_t refused = 0;
  std::thread producer([&] {
    for (std::uint64_t seq = 1; seq <= kCount;) {
      ChannelPayload* p = c.acquire();
      if (!p) {
        ++refused;
        std::this_thread::yield();
        continue;
      }
      p->seq = seq;
      for (auto& v : p->data) v = seq;
      c.send();
      ++seq;
    }
    c.close();
  });
  std::uint64_t expected = 1, torn = 0;
  while (!c.drained()) {
    const ChannelPayload* p = c.receive();
    if (!p) {
      std::this_thread::yield();
      continue;
    }
    EXPECT_EQ(p->seq, expected);
    for (auto v : p->data) torn += v != p->seq;
    ++expected;
    c.release();
  }
  producer.join();
  EXPECT_EQ(expected, kCount + 1);
  EXPECT_EQ(torn, 0u) << "a slot was read while being written";
  std::printf("slot channel: %llu acquire() refusals while the consumer was behind\n",
              static_cast<unsigned long long>(refused));
}

TEST(InferenceResults, CopiesEachResultIntoItsSlotAndCountsWhatFindsNoRoom) {
  InferenceResults r(/*max_region_points=*/4, /*max_completed_points=*/3);
  float xyz[12];
  std::uint8_t labels[4] = {1, 2, 3, 4};
  for (int i = 0; i < 12; ++i) xyz[i] = static_cast<float>(i);
  SegmentedObject object;
  object.label = 2;
  object.points = 4;
  SegmentationMsg m;
  m.cycle = 7;
  m.count = 4;
  m.xyz = xyz;
  m.labels = labels;
  m.objects = &object;
  m.object_count = 1;
  r.publish_segmentation(m);
  // The worker reuses its buffers at once: the slot must hold its own copy.
  xyz[0] = -1;
  labels[0] = 9;
  m.cycle = 8;
  r.publish_segmentation(m);
  m.cycle = 9;
  r.publish_segmentation(m);  // both slots in flight: dropped, counted
  EXPECT_EQ(r.dropped_segmentations(), 1u);

  const SegmentationMsg* a = r.next_segmentation();
  ASSERT_NE(a, nullptr);
  EXPECT_EQ(a->cycle, 7u);
  ASSERT_EQ(a->count, 4u);
  EXPECT_EQ(a->xyz[0], 0.0f);
  EXPECT_EQ(a->xyz[11], 11.0f);
  EXPECT_EQ(a->labels[0], 1);
  ASSERT_EQ(a->object_count, 1u);
  EXPECT_EQ(a->objects[0].label, 2u);
  EXPECT_NE(a->xyz, xyz) << "points into the slot, not the worker's buffer";
  r.done_segmentation();
  const SegmentationMsg* b = r.next_segmentation();
  ASSERT_NE(b, nullptr);
  EXPECT_EQ(b->cycle, 8u);
  EXPECT_EQ(b->xyz[0], -1.0f);
  EXPECT_EQ(b->labels[0], 9);
  r.done_segmentation();
  EXPECT_EQ(r.next_segmentation(), nullptr);

  // A completion larger than the slot is cut to the slot's room.
  float done[15];
  for (int i = 0; i < 15; ++i) done[i] = static_cast<float>(100 + i);
  CompletedObjectMsg c;
  c.cycle = 7;
  c.count = 5;
  c.xyz = done;
  r.publish_completion(c);
  const CompletedObjectMsg* got = r.next_completion();
  ASSERT_NE(got, nullptr);
  EXPECT_EQ(got->count, 3u);
  EXPECT_EQ(got->xyz[8], 108.0f);
  r.done_completion();

  WorkerCycleMsg w;
  w.cycles = 3;
  w.budget_used = 0.4;
  r.report_cycle(w);
  w.cycles = 4;
  w.budget_used = 0.6;
  r.report_cycle(w);
  EXPECT_EQ(r.last_cycle().cycles, 4u) << "the newest report";
  EXPECT_DOUBLE_EQ(r.last_cycle().budget_used, 0.6);
  EXPECT_FALSE(r.drained());
  r.close();
  EXPECT_TRUE(r.drained());
}

TEST(LatestValue, TheReaderSeesOnlyWholeSamplesNewerThanTheLast) {
  LatestValue<StatusSample> v;
  EXPECT_EQ(v.read(), nullptr) << "nothing published yet";
  constexpr std::uint64_t kCount = 200000;
  std::atomic<bool> done{false};
  std::thread writer([&] {
    for (std::uint64_t seq = 1; seq <= kCount; ++seq) {
      StatusSample& s = v.buffer();
      s.seq = seq;
      for (auto& c : s.copies) c = seq;
      v.publish();
    }
    done.store(true);
  });
  std::uint64_t last = 0, torn = 0, backwards = 0, seen = 0;
  while (!done.load() || last != kCount) {
    const StatusSample* s = v.read();
    if (!s) continue;
    for (auto c : s->copies) torn += c != s->seq;
    backwards += s->seq < last;
    seen += s->seq != last;
    last = s->seq;
  }
  writer.join();
  EXPECT_EQ(torn, 0u);
  EXPECT_EQ(backwards, 0u);
  EXPECT_EQ(last, kCount) << "the last sample published is the one read";
  EXPECT_GT(seen, 0u);
}

TEST(PipelineStatusMsg, AStageIsStalledOnlyWhileRunningWithAnOldHeartbeat) {
  PipelineStatusMsg m;
  m.stage_count = 3;
  m.stages[0] = {"grabber", 0, 0, 0, 0, 0, 0, 1'000, false};
  m.stages[1] = {"echo_filter", 0, 0, 0, 0, 0, 0, 0, false};  // not started: healthy
  m.stages[2] = {"voxel_hash", 0, 0, 0, 0, 0, 0, 100, true};  // finished: healthy
  EXPECT_FALSE(m.all_started());
  EXPECT_EQ(m.stalled(2'000, 5'000), nullptr);
  const StageStatusRow* s = m.stalled(10'000, 5'000);
  ASSERT_NE(s, nullptr);
  EXPECT_STREQ(s->name, "grabber");
  m.stages[1].last_step_ns = 9'000;
  EXPECT_TRUE(m.all_started());
  EXPECT_STREQ(m.stalled(10'000, 5'000)->name, "grabber");
  m.stages[0].last_step_ns = 9'500;
  EXPECT_EQ(m.stalled(10'000, 5'000), nullptr);
}
