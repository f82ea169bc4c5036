#pragma once
// CalibHealthStage: the live calibration health figure's thread (SurfaceHealthMonitor,
// docs/calibration.md "Live health"). Drains a points tap of the voxel hash stage (each frame's
// back-projected points in the base frame, with the flange pose) into the monitor and publishes
// the figure at every pass end.
//
// Thread: "health" ([threads.health]), off the acquisition core, SCHED_OTHER.
//
// Contract
// - Constructed on the main thread with every buffer (the monitor's, from [calib_health]);
//   step() allocates nothing, takes no locks, logs nothing, never throws.
// - Acquisition does not wait on it in a live run: its tap loses a batch when full (counted,
//   batches_missed). In an unpaced replay the tap is lossless (the voxel hash stage waits for
//   room), so a replay computes the same figure every time.
// - Not watched by the stall detector: a health monitor must never get the scan restarted.
// - Finishes when its tap is closed and drained, after ending the last pass.
// - latest(): the newest figure, for one reader thread (Pipeline::publish_status, the main
//   thread); figure(): the monitor's own, read once the stage's thread is joined.
#include <atomic>
#include <cstdint>

#include "pipeline/health/surface_health.h"
#include "pipeline/runtime/latest_value.h"
#include "pipeline/runtime/spsc_ring.h"
#include "pipeline/runtime/stage.h"

namespace echosight {

class CalibHealthStage final : public Stage {
 public:
  // misses: the voxel hash stage's count of batches this tap lost (nullptr: none).
  CalibHealthStage(const CalibHealthParams& params, SpscRing<PointBatchMsg>* tap,
                   const std::atomic<std::uint64_t>* misses);

  Step step() noexcept override;
  void finish() noexcept override;
  TimeNs idle_wait_ns() const noexcept override { return 20'000'000; }
  bool watched() const noexcept override { return false; }

  LatestValue<CalibHealthFigure>& latest() noexcept { return latest_; }
  // After join (or from the stage's own thread): the monitor's figure with batches_missed.
  CalibHealthFigure figure() const noexcept {
    CalibHealthFigure f = monitor_.figure();
    f.batches_missed = batches_missed();
    return f;
  }
  const SurfaceHealthMonitor& monitor() const noexcept { return monitor_; }
  // Batches the tap lost (any thread).
  std::uint64_t batches_missed() const noexcept {
    return misses_ ? misses_->load(std::memory_order_relaxed) : 0;
  }

 private:
  void publish() noexcept;
  SurfaceHealthMonitor monitor_;
  SpscRing<PointBatchMsg>* tap_;
  const std::atomic<std::uint64_t>* misses_;
  std::uint64_t published_evaluations_ = ~std::uint64_t{0};
  TimeNs last_capture_ns_ = 0;
  LatestValue<CalibHealthFigure> latest_;
};

}  // namespace echosight
