#include "pipeline/health/calib_health_stage.h"

namespace echosight {

CalibHealthStage::CalibHealthStage(const CalibHealthParams& params, SpscRing<PointBatchMsg>* tap,
                                   const std::atomic<std::uint64_t>* misses)
    : Stage("health"), monitor_(params), tap_(tap), misses_(misses) {
  publish();  // enabled, unknown: readers see the monitor from the start
}

void CalibHealthStage::publish() noexcept {
  CalibHealthFigure& f = latest_.buffer();
  f = figure();
  latest_.publish();
  published_evaluations_ = f.evaluations;
}

Stage::Step CalibHealthStage::step() noexcept {
  // A bounded burst per step, so the heartbeat and the figure keep up with a full tap.
  int n = 0;
  for (; n < 64; ++n) {
    const PointBatchMsg* b = tap_->front();
    if (b == nullptr) break;
    const TimeNs t0 = monotonic_ns();
    counters_.count_in();
    const std::uint32_t count = b->header.count <= kMaxBeams ? b->header.count : kMaxBeams;
    monitor_.add_frame(b->header, b->points, count);
    last_capture_ns_ = b->header.t_capture_ns;
    tap_->pop();
    counters_.count_out();
    counters_.service.record(monotonic_ns() - t0);
  }
  if (monitor_.figure().evaluations != published_evaluations_) publish();
  if (n > 0) return Step::kWorked;
  return tap_->drained() ? Step::kFinished : Step::kIdle;
}

void CalibHealthStage::finish() noexcept {
  monitor_.end_pass(last_capture_ns_);  // the scan's last pass
  publish();
}

}  // namespace echosight
