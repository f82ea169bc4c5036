#pragma once
// RecorderStage: the session recording. Drains the record taps (raw frames, accepted poses),
// the voxel hash stage's per-frame points, a scene snapshot every scene_period_s and the status
// message every status_period_s into an MCAP file (mcap_writer.h) as ROS 2 messages
// (ros2_messages.h), closing a chunk at least every flush_s so a crash loses at most that much.
// docs/file-formats.md lists the channels.
//
// Thread: "recorder" ([threads.recorder]), off the acquisition core, SCHED_OTHER.
//
// Contract
// - Constructed on the main thread with every buffer (the writer's, the taps'); step()
//   allocates nothing, takes no locks, never throws.
// - Acquisition never waits on it in a live run: its inputs are taps that lose and count a
//   copy when full (record_taps.h), a points tap (the voxel hash stage counts what it could not
//   copy) and a snapshot exchange. In an unpaced replay the taps are lossless instead.
// - A write error (disk full, unwritable) stops the recording with one error (error()): the
//   taps are then drained and counted as dropped ("write_failed"), scanning goes on.
// - Not watched by the stall detector: a slow disk makes the recording drop, not the scan
//   restart.
// - Finishes when every input is closed and drained; the file is closed (summary, footer) by
//   the application on the main thread after the pipeline is joined.
#include <atomic>
#include <cstdint>

#include "pipeline/mcap/mcap_writer.h"
#include "pipeline/messages/pipeline_status_msg.h"
#include "pipeline/messages/point_batch_msg.h"
#include "pipeline/messages/record_taps.h"
#include "pipeline/record/record_params.h"
#include "pipeline/runtime/latest_value.h"
#include "pipeline/runtime/stage.h"
#include "pipeline/voxel/voxel_snapshot.h"

namespace echosight {

struct RecorderInputs {
  FrameRecordTap* frames = nullptr;  // null: frames not recorded
  PoseRecordTap* poses = nullptr;
  CanRecordTap* can = nullptr;                // the bridge's frames (a CAN pose source), or null
  SpscRing<PointBatchMsg>* points = nullptr;  // null: points not recorded
  const std::atomic<std::uint64_t>* points_missed = nullptr;  // the voxel hash stage's count
  VoxelSnapshotExchange* scenes = nullptr;                    // null: no scenes
  LatestValue<PipelineStatusMsg>* status = nullptr;
  const Stage* upstream = nullptr;  // the voxel hash stage: its end ends the scenes
  int width = 0, height = 0;        // the frames' size
};

class RecorderStage final : public Stage {
 public:
  // Registers the channels on the writer (main thread).
  RecorderStage(mcap::McapWriter* writer, const RecordParams& params, const RecorderInputs& in);

  Step step() noexcept override;
  TimeNs idle_wait_ns() const noexcept override { return 5'000'000; }
  bool watched() const noexcept override { return false; }

  // Any thread.
  std::uint64_t frames() const noexcept { return n_frames_.load(std::memory_order_relaxed); }
  std::uint64_t poses() const noexcept { return n_poses_.load(std::memory_order_relaxed); }
  std::uint64_t point_batches() const noexcept { return n_points_.load(std::memory_order_relaxed); }
  std::uint64_t can_frames() const noexcept { return n_can_.load(std::memory_order_relaxed); }
  std::uint64_t scenes() const noexcept { return n_scenes_.load(std::memory_order_relaxed); }
  std::uint64_t statuses() const noexcept { return n_status_.load(std::memory_order_relaxed); }
  std::uint64_t dropped() const noexcept { return counters_.total_drops(); }
  bool failed() const noexcept { return failed_.load(std::memory_order_acquire); }
  const char* error() const noexcept { return failed() ? writer_->error() : ""; }

 private:
  bool record_frame(const FrameMsg& f) noexcept;
  bool record_pose(const PoseSample& p) noexcept;
  bool record_can(const RawCanFrame& f) noexcept;
  bool record_points(const PointBatchMsg& b) noexcept;
  bool record_scene(const VoxelSnapshot& s) noexcept;
  bool record_status(const PipelineStatusMsg& s) noexcept;
  bool note(bool ok, int reason_if_not) noexcept;
  void count_tap_misses() noexcept;
  // Adds what a producer lost since the last look (`*seen`) to the input, as tap_full drops.
  void count_misses(const std::atomic<std::uint64_t>* missed, std::uint64_t* seen) noexcept;

  mcap::McapWriter* writer_;
  RecordParams params_;
  RecorderInputs in_;
  std::uint16_t ch_frames_ = 0, ch_poses_ = 0, ch_can_ = 0, ch_points_ = 0, ch_scenes_ = 0,
                ch_status_ = 0;
  TimeNs flush_ns_, status_period_ns_;
  TimeNs chunk_opened_ns_ = 0, next_status_ns_ = 0;
  PeriodicSnapshotReader scenes_;
  std::uint64_t last_status_sample_ = 0;
  std::uint64_t frame_misses_seen_ = 0, pose_misses_seen_ = 0, point_misses_seen_ = 0;
  std::uint64_t can_misses_seen_ = 0;
  int r_tap_full_ = 0, r_too_large_ = 0, r_write_failed_ = 0;
  std::atomic<bool> failed_{false};
  std::atomic<std::uint64_t> n_frames_{0}, n_poses_{0}, n_points_{0}, n_scenes_{0}, n_status_{0},
      n_can_{0};
  char status_text_[16384];
};

}  // namespace echosight
