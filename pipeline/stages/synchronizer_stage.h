#pragma once
// SynchronizerStage: gives each frame the pose at its capture time.
//
// Thread: "synchronizer". Inputs: frames ring (grabber), poses ring (pose reader). Output:
// synced ring (echo filter); dropped frames travel too, flagged, so their pool slot returns.
// Frame time on the pose clock: t_pose = t_capture + time_offset (PLUS's LocalTimeOffsetSec).
// Pose: translation interpolated linearly, rotation by SLERP between the two bracketing poses.
// A frame whose bracketing poses have not arrived waits up to max_wait (since it was grabbed),
// then is dropped; a frame is never back-projected with a stale or extrapolated pose.
// Drops by reason (SyncDrop): no_pose_in_time, pose_gap (bracketing poses further apart than
// max_gap), before_first_pose, poses_ended, overload (live sources only: oldest-first once the
// frame backlog exceeds overload_backlog).
// Pose history: a fixed circular buffer; old poses are evicted only once no pending frame can
// need them (or, for live pose sources, when the pose ring fills).
#include <cstdint>
#include <memory>
#include <string>

#include "pipeline/messages/frame_msg.h"
#include "pipeline/messages/pose_sample.h"
#include "pipeline/messages/synced_frame_msg.h"
#include "pipeline/runtime/spsc_ring.h"
#include "pipeline/runtime/stage.h"
#include "pipeline/stages/sync_params.h"

namespace echosight {

// The interpolation, exposed for tests and tools: pose at t between a (t_a <= t) and b (t <= t_b).
void interpolate_pose(const PoseSample& a, const PoseSample& b, TimeNs t, double position_m[3],
                      double xyzw[4]) noexcept;

class SynchronizerStage final : public Stage {
 public:
  SynchronizerStage(const SyncParams& params, SpscRing<FrameMsg>* frames,
                    SpscRing<PoseSample>* poses, SpscRing<SyncedFrameMsg>* out, bool frames_live,
                    bool poses_live);
  Step step() noexcept override;
  void finish() noexcept override { out_->close(); }
  TimeNs idle_wait_ns() const noexcept override { return idle_wait_; }
  int drop_reason_index(SyncDrop d) const noexcept { return reason_[static_cast<int>(d)]; }

 private:
  enum class Bracket { kOk, kWait, kBefore, kGap };
  void pull_poses(const FrameMsg* pending, TimeNs t_pose) noexcept;
  Bracket bracket(TimeNs t, const PoseSample** a, const PoseSample** b) const noexcept;
  bool emit(const FrameMsg& f, TimeNs t_pose, SyncDrop drop, const PoseSample* a,
            const PoseSample* b) noexcept;
  const PoseSample& hist(std::size_t i) const noexcept { return history_[(head_ + i) % cap_]; }

  SyncParams params_;
  TimeNs offset_ns_, max_gap_ns_, max_wait_ns_;
  SpscRing<FrameMsg>* frames_;
  SpscRing<PoseSample>* poses_;
  SpscRing<SyncedFrameMsg>* out_;
  bool frames_live_, poses_live_;
  std::unique_ptr<PoseSample[]> history_;
  std::size_t cap_, head_ = 0, count_ = 0;
  int reason_[8] = {};
  TimeNs idle_wait_ = 20'000'000;
};

}  // namespace echosight
