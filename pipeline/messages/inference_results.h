#pragma once
// InferenceResults: the segmentation worker -> DDS publisher link. The worker's sink calls copy
// each result into a preallocated slot and return; the publisher, on its own thread, takes the
// slots in order and writes them to DDS. So no DDS call (and none of Cyclone's allocations or
// locks) ever runs on the budgeted worker's thread, and a slow publisher costs the worker a
// counted drop, never a wait.
//
// Contract
// - Constructed on the main thread with room for max_region_points labelled points and
//   max_completed_points completed points per slot; nothing allocates afterwards.
// - Producer: the worker's thread (the SegmentationSink calls). Consumer: the publisher's
//   thread (next_* / done_* / drained / last_cycle). attach_consumer() before either starts.
// - Results that find every slot in flight are dropped and counted (dropped_*); the cycle
//   reports go through a ring of their own, dropped when it is full (the publisher only keeps
//   the newest).
#include <algorithm>
#include <atomic>
#include <cstdint>
#include <vector>

#include "pipeline/messages/segmentation_msg.h"
#include "pipeline/runtime/slot_channel.h"

namespace echosight {

class InferenceResults final : public SegmentationSink {
 public:
  struct Segmentation {
    SegmentationMsg msg;  // its pointers point into the vectors below
    std::vector<float> xyz;
    std::vector<std::uint8_t> labels;
    std::vector<std::uint64_t> keys;
    SegmentedObject object;
  };
  struct Completion {
    CompletedObjectMsg msg;  // msg.xyz, labels, measured point into the vectors below
    std::vector<float> xyz;
    std::vector<std::uint8_t> labels, measured;
  };
  static constexpr std::uint32_t kSlots = 2;  // one being written to DDS, one being filled

  InferenceResults(std::size_t max_region_points, std::size_t max_completed_points)
      : segmentations_(kSlots),
        completions_(kSlots),
        cycles_(16),
        max_completed_(max_completed_points) {
    for (Segmentation& s : segmentations_.slots()) {
      s.xyz.resize(3 * max_region_points);
      s.labels.resize(max_region_points);
      s.keys.resize(max_region_points);
    }
    for (Completion& c : completions_.slots()) {
      c.xyz.resize(3 * max_completed_points);
      c.labels.resize(max_completed_points);
      c.measured.resize(max_completed_points);
    }
  }
  void attach_consumer(Doorbell* bell) noexcept {
    segmentations_.attach_consumer(bell);
    completions_.attach_consumer(bell);
    cycles_.attach(bell, nullptr);
  }

  // --- producer: the worker's thread ---
  void publish_segmentation(const SegmentationMsg& m) noexcept override {
    Segmentation* s = segmentations_.acquire();
    if (!s) return bump(dropped_segmentations_);
    const std::size_t n = std::min(m.count, s->labels.size());
    std::copy(m.xyz, m.xyz + 3 * n, s->xyz.data());
    std::copy(m.labels, m.labels + n, s->labels.data());
    if (m.keys) std::copy(m.keys, m.keys + n, s->keys.data());
    s->msg = m;
    s->msg.count = n;
    s->msg.xyz = s->xyz.data();
    s->msg.labels = s->labels.data();
    s->msg.keys = m.keys ? s->keys.data() : nullptr;
    s->msg.object_count = std::min<std::size_t>(m.object_count, 1);
    if (s->msg.object_count) s->object = m.objects[0];
    s->msg.objects = &s->object;
    segmentations_.send();
  }
  void publish_completion(const CompletedObjectMsg& m) noexcept override {
    Completion* c = completions_.acquire();
    if (!c) return bump(dropped_completions_);
    const std::size_t n = std::min(m.count, c->xyz.size() / 3);
    std::copy(m.xyz, m.xyz + 3 * n, c->xyz.data());
    if (m.labels) std::copy(m.labels, m.labels + n, c->labels.data());
    if (m.measured) std::copy(m.measured, m.measured + n, c->measured.data());
    c->msg = m;
    c->msg.count = n;
    c->msg.xyz = c->xyz.data();
    c->msg.labels = m.labels ? c->labels.data() : nullptr;
    c->msg.measured = m.measured ? c->measured.data() : nullptr;
    completions_.send();
  }
  void report_cycle(const WorkerCycleMsg& m) noexcept override { (void)cycles_.try_push(m); }
  void close() noexcept override {
    segmentations_.close();
    completions_.close();
    cycles_.close();
  }

  // --- consumer: the publisher's thread ---
  const SegmentationMsg* next_segmentation() noexcept {
    const Segmentation* s = segmentations_.receive();
    return s ? &s->msg : nullptr;
  }
  void done_segmentation() noexcept { segmentations_.release(); }
  const CompletedObjectMsg* next_completion() noexcept {
    const Completion* c = completions_.receive();
    return c ? &c->msg : nullptr;
  }
  void done_completion() noexcept { completions_.release(); }
  // The newest cycle report (drains the ring); {} before the first.
  const WorkerCycleMsg& last_cycle() noexcept {
    while (const WorkerCycleMsg* m = cycles_.front()) last_ = *m, cycles_.pop();
    return last_;
  }
  // The worker has closed the link and every result was taken.
  bool drained() noexcept {
    return segmentations_.drained() && completions_.drained() && cycles_.closed();
  }

  // --- any thread ---
  std::size_t max_completed_points() const noexcept { return max_completed_; }
  std::uint64_t dropped_segmentations() const noexcept {
    return dropped_segmentations_.load(std::memory_order_relaxed);
  }
  std::uint64_t dropped_completions() const noexcept {
    return dropped_completions_.load(std::memory_order_relaxed);
  }

 private:
  static void bump(std::atomic<std::uint64_t>& a) noexcept {
    a.store(a.load(std::memory_order_relaxed) + 1, std::memory_order_relaxed);
  }
  SlotChannel<Segmentation> segmentations_;
  SlotChannel<Completion> completions_;
  SpscRing<WorkerCycleMsg> cycles_;
  WorkerCycleMsg last_;  // consumer side only
  std::size_t max_completed_;
  std::atomic<std::uint64_t> dropped_segmentations_{0}, dropped_completions_{0};
};

}  // namespace echosight
