#pragma once
// PoseReaderStage: reads TrackedToBase poses from a PoseSource, validates them and pushes
// PoseSample to the synchronizer.
//
// Thread: "pose_reader". Output: poses ring. Poses are never dropped for lack of space: on a
// full ring the stage holds the pose and sleeps until the synchronizer pops.
// Rejections (counted by reason, see PoseReject): what the source reports (malformed, invalid)
// and, for every source alike, non-finite values, quaternions whose norm is off by more than
// 1e-3 (others are renormalised), timestamps older than (out_of_order) or equal to
// (duplicate) the last accepted one.
#include <atomic>

#include "pipeline/messages/pose_sample.h"
#include "pipeline/messages/record_taps.h"
#include "pipeline/runtime/spsc_ring.h"
#include "pipeline/runtime/stage.h"
#include "pipeline/sources/pose_source.h"

namespace echosight {

class PoseReaderStage final : public Stage {
 public:
  PoseReaderStage(PoseSource* source, SpscRing<PoseSample>* out, bool pace,
                  const std::atomic<bool>* stop);
  Step step() noexcept override;
  void finish() noexcept override {
    out_->close();
    if (tap_) tap_->ring.close();
  }
  TimeNs idle_wait_ns() const noexcept override { return 2'000'000; }
  // Exposed for tests: the checks every pose passes.
  static PoseReject validate(const PoseSample& p, TimeNs last_t) noexcept;
  // Before start: every accepted pose, as the source gave it (before renormalising), is also
  // offered to the session recorder (record_taps.h).
  void set_record_tap(PoseRecordTap* tap) noexcept { tap_ = tap; }
  std::uint64_t last_reject_where() const noexcept {
    return last_where_.load(std::memory_order_relaxed);
  }

 private:
  PoseSource* source_;
  SpscRing<PoseSample>* out_;
  bool pace_;
  const std::atomic<bool>* stop_;
  int reason_[static_cast<int>(PoseReject::kCount)] = {};
  bool holding_ = false;
  PoseSample held_;
  PoseRecordTap* tap_ = nullptr;
  PoseSample raw_;  // held_ as read, for the tap
  bool tap_pending_ = false;
  TimeNs last_t_ = INT64_MIN;
  std::atomic<std::uint64_t> last_where_{0};
};

}  // namespace echosight
