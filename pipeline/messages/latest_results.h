#pragma once
// LatestResults: the newest segmentation and completed object of a run, kept for the files the
// run leaves when it ends (cloud.ply's labels, object.ply, object_completed.ply, objects.json;
// pipeline/apps/run_outputs.h), and when the object of interest was first detected.
// SinkTee: hands the worker's results to two sinks (the DDS link and this record).
//
// Contract
// - Constructed on the main thread with room for max_region_points labelled points and
//   max_completed_points completed points; the sink calls (the worker's thread) copy into that
//   room and never allocate, lock or block.
// - The accessors are for the main thread once the worker's thread has been joined (the join
//   orders the copies before the reads): nothing here is synchronised for a reader while the
//   worker runs.
#include <algorithm>
#include <cstdint>
#include <vector>

#include "pipeline/messages/segmentation_msg.h"

namespace echosight {

class LatestResults final : public SegmentationSink {
 public:
  LatestResults(std::size_t max_region_points, std::size_t max_completed_points)
      : xyz_(3 * max_region_points),
        labels_(max_region_points),
        keys_(max_region_points),
        completed_xyz_(3 * max_completed_points),
        completed_labels_(max_completed_points),
        completed_measured_(max_completed_points) {}

  // --- the worker's thread ---
  void publish_segmentation(const SegmentationMsg& m) noexcept override {
    const std::size_t n = std::min(m.count, labels_.size());
    std::copy(m.xyz, m.xyz + 3 * n, xyz_.data());
    std::copy(m.labels, m.labels + n, labels_.data());
    if (m.keys) std::copy(m.keys, m.keys + n, keys_.data());
    seg_ = m;
    seg_.count = n;
    seg_.xyz = xyz_.data();
    seg_.labels = labels_.data();
    seg_.keys = m.keys ? keys_.data() : nullptr;
    seg_.object_count = std::min<std::size_t>(m.object_count, 1);
    if (seg_.object_count) {
      object_ = m.objects[0];
      if (!first_detected_capture_ns_) {
        first_detected_capture_ns_ = m.t_capture_ns;
        first_detected_cycle_ = m.cycle;
      }
    }
    seg_.objects = &object_;
    ++segmentations_;
  }
  void publish_completion(const CompletedObjectMsg& m) noexcept override {
    const std::size_t n = std::min(m.count, completed_labels_.size());
    std::copy(m.xyz, m.xyz + 3 * n, completed_xyz_.data());
    if (m.labels) std::copy(m.labels, m.labels + n, completed_labels_.data());
    if (m.measured) std::copy(m.measured, m.measured + n, completed_measured_.data());
    completion_ = m;
    completion_.count = n;
    completion_.xyz = completed_xyz_.data();
    completion_.labels = m.labels ? completed_labels_.data() : nullptr;
    completion_.measured = m.measured ? completed_measured_.data() : nullptr;
    ++completions_;
  }

  // --- the main thread, after the worker's thread has been joined ---
  // The newest published segmentation / completion, or null before the first.
  const SegmentationMsg* segmentation() const noexcept { return segmentations_ ? &seg_ : nullptr; }
  const CompletedObjectMsg* completion() const noexcept {
    return completions_ ? &completion_ : nullptr;
  }
  std::uint64_t segmentations() const noexcept { return segmentations_; }
  std::uint64_t completions() const noexcept { return completions_; }
  // The first published cycle that cut out an object: its cycle and the capture stamp of the
  // newest frame it saw (0: never).
  std::uint64_t first_detected_cycle() const noexcept { return first_detected_cycle_; }
  TimeNs first_detected_capture_ns() const noexcept { return first_detected_capture_ns_; }

 private:
  std::vector<float> xyz_;
  std::vector<std::uint8_t> labels_;
  std::vector<std::uint64_t> keys_;
  SegmentationMsg seg_;
  SegmentedObject object_;
  std::vector<float> completed_xyz_;
  std::vector<std::uint8_t> completed_labels_, completed_measured_;
  CompletedObjectMsg completion_;
  std::uint64_t segmentations_ = 0, completions_ = 0, first_detected_cycle_ = 0;
  TimeNs first_detected_capture_ns_ = 0;
};

class SinkTee final : public SegmentationSink {
 public:
  SinkTee(SegmentationSink* a, SegmentationSink* b) : a_(a), b_(b) {}
  void publish_segmentation(const SegmentationMsg& m) noexcept override {
    if (a_) a_->publish_segmentation(m);
    if (b_) b_->publish_segmentation(m);
  }
  void publish_completion(const CompletedObjectMsg& m) noexcept override {
    if (a_) a_->publish_completion(m);
    if (b_) b_->publish_completion(m);
  }
  void report_cycle(const WorkerCycleMsg& m) noexcept override {
    if (a_) a_->report_cycle(m);
    if (b_) b_->report_cycle(m);
  }
  void close() noexcept override {
    if (a_) a_->close();
    if (b_) b_->close();
  }

 private:
  SegmentationSink *a_, *b_;
};

}  // namespace echosight
