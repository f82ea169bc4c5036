#pragma once
// Stage: one step of the dataflow pipeline, run on its own pinned thread by StageRunner.
//
// Contract
// - Constructed on the main thread with every buffer it needs (sized from the config);
//   step() runs only on the stage's thread and must not allocate, lock, log or throw.
// - step() returns kWorked after consuming or producing something, kIdle when it found nothing
//   to do (the runner then sleeps on the stage's Doorbell, which its input rings ring), and
//   kFinished once its inputs are drained and closed (or its source ended / was stopped).
// - finish() runs once on the stage's thread after the last step; it closes the output rings so
//   downstream stages drain and finish in turn.
#include <atomic>

#include "pipeline/runtime/clock.h"
#include "pipeline/runtime/doorbell.h"
#include "pipeline/runtime/stage_counters.h"

namespace echosight {

class Stage {
 public:
  enum class Step { kWorked, kIdle, kFinished };

  explicit Stage(const char* name) : counters_(name) {}
  virtual ~Stage() = default;
  Stage(const Stage&) = delete;
  Stage& operator=(const Stage&) = delete;

  virtual Step step() noexcept = 0;
  virtual void finish() noexcept {}
  // Longest sleep while idle; stages with deadlines (the synchronizer's bounded wait) shorten it.
  virtual TimeNs idle_wait_ns() const noexcept { return 20'000'000; }
  // Whether the stall detector (the systemd watchdog) watches this stage: false for a stage
  // whose step may rightly block on something slow outside the scan (the checkpoint writer on
  // a slow disk), which must not get the scan restarted.
  virtual bool watched() const noexcept { return true; }

  const char* name() const noexcept { return counters_.name(); }
  Doorbell& doorbell() noexcept { return bell_; }
  StageCounters& counters() noexcept { return counters_; }
  const StageCounters& counters() const noexcept { return counters_; }

  // Heartbeat for the supervisor / watchdog: updated by the runner after every step.
  std::atomic<TimeNs> last_step_ns{0};
  std::atomic<bool> finished{false};
  // Test hook (the watchdog test): once set, the runner stops calling step() and stops the
  // heartbeat, as a stage stuck in a driver call would. Never set in normal operation.
  std::atomic<bool> test_hang{false};

 protected:
  StageCounters counters_;
  Doorbell bell_;
};

}  // namespace echosight
