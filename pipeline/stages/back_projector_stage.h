#pragma once
// BackProjectorStage: echo batches -> point batches in the base frame.
// Thread: "back_projector". Input: echoes ring. Output: points ring. No drops: it waits for room.
#include "pipeline/echo/back_projector.h"
#include "pipeline/runtime/spsc_ring.h"
#include "pipeline/runtime/stage.h"

namespace echosight {

class BackProjectorStage final : public Stage {
 public:
  BackProjectorStage(BackProjector* projector, SpscRing<EchoBatchMsg>* in,
                     SpscRing<PointBatchMsg>* out)
      : Stage("back_projector"), projector_(projector), in_(in), out_(out) {}
  Step step() noexcept override {
    EchoBatchMsg* e = in_->front();
    if (e == nullptr) return in_->drained() ? Step::kFinished : Step::kIdle;
    PointBatchMsg* p = out_->claim();
    if (p == nullptr) return Step::kIdle;  // the hash stage's pop rings us
    const TimeNs t0 = monotonic_ns();
    counters_.count_in();
    projector_->project(*e, p);
    in_->pop();
    p->header.trace.projected_ns = monotonic_ns();
    out_->publish();
    counters_.count_out();
    counters_.service.record(monotonic_ns() - t0);
    return Step::kWorked;
  }
  void finish() noexcept override { out_->close(); }

 private:
  BackProjector* projector_;
  SpscRing<EchoBatchMsg>* in_;
  SpscRing<PointBatchMsg>* out_;
};

}  // namespace echosight
