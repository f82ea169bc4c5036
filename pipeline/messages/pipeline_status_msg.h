#pragma once
// PipelineStatusMsg: the running pipeline's counters and health in one typed sample. Owner: the
// stage graph (Pipeline::sample_status, main thread), which is the only code that reads the
// stages' counters for reporting; it publishes each sample on a LatestValue feed. Consumers:
// the DDS status topic (the publisher's thread), the systemd watchdog, the progress line and
// summary.json (the main thread), and whatever joins later (a recorder) - none of them sees the
// Pipeline.
//
// Plain data, fixed size: names point at strings that live as long as the pipeline (stage,
// ring and counter names never change once it has started).
#include <cstdint>

#include "pipeline/messages/calib_health_msg.h"
#include "pipeline/runtime/clock.h"

namespace echosight {

struct StageStatusRow {
  const char* name = "";
  std::uint64_t in = 0, out = 0, dropped = 0;
  double service_p50_us = 0, service_p99_us = 0, service_max_us = 0;
  TimeNs last_step_ns = 0;  // heartbeat: 0 until its thread has stepped once
  bool finished = false;
  bool watched = true;  // by the stall detector (Stage::watched)
};

struct RingStatusRow {
  const char* name = "";
  std::uint64_t capacity = 0, depth = 0, high_water = 0;
};

struct CounterRow {
  const char* name = "";
  std::uint64_t value = 0;
};

struct PipelineStatusMsg {
  static constexpr int kMaxStages = 12;
  static constexpr int kMaxRings = 8;
  static constexpr int kMaxCounters = 128;

  TimeNs t_ns = 0;           // when it was sampled
  std::uint64_t sample = 0;  // 1, 2, ... per published sample
  // Frames: in = used + dropped + in flight. Drops by reason are read before the totals, so
  // in - used - (sum of the reasons) >= 0 in every sample.
  std::uint64_t frames_in = 0, frames_used = 0, frames_dropped = 0, frames_expected = 0;
  std::uint64_t points_inserted = 0;
  std::uint64_t batches_not_published = 0;  // the voxel hash stage's taps that were full
  double end_to_end_p50_us = 0, end_to_end_p99_us = 0, end_to_end_max_us = 0;
  bool acquisition_finished = false;  // the voxel hash stage has finished: the map is final
  CalibHealthFigure calib_health;     // the live calibration figure (enabled false: off)

  int stage_count = 0;  // the stage table: acquisition stages in order, then extra consumers
  StageStatusRow stages[kMaxStages];
  int ring_count = 0;
  RingStatusRow rings[kMaxRings];
  int counter_count = 0;  // every named counter: stage drops by reason, source counters, memory
  CounterRow counters[kMaxCounters];

  // The first running stage whose heartbeat is older than max_age_ns at `now` (finished stages
  // and those not yet started count as healthy), or nullptr.
  const StageStatusRow* stalled(TimeNs now, TimeNs max_age_ns) const noexcept {
    for (int i = 0; i < stage_count; ++i) {
      const StageStatusRow& s = stages[i];
      if (s.watched && !s.finished && s.last_step_ns != 0 && now - s.last_step_ns > max_age_ns)
        return &s;
    }
    return nullptr;
  }
  // Every stage's thread has stepped at least once.
  bool all_started() const noexcept {
    for (int i = 0; i < stage_count; ++i)
      if (stages[i].last_step_ns == 0) return false;
    return stage_count > 0;
  }
};

}  // namespace echosight
