#include "pipeline/stages/echo_filter_stage.h"

namespace echosight {

EchoFilterStage::EchoFilterStage(EchoFilter* filter, FramePool* pool, SpscRing<SyncedFrameMsg>* in,
                                 SpscRing<EchoBatchMsg>* out)
    : Stage("echo_filter"), filter_(filter), pool_(pool), in_(in), out_(out) {
  no_echo_ = counters_.add_reason("no_echo");
}

Stage::Step EchoFilterStage::step() noexcept {
  SyncedFrameMsg* s = in_->front();
  if (s == nullptr) return in_->drained() ? Step::kFinished : Step::kIdle;
  if (s->drop != SyncDrop::kNone) {
    (void)pool_->free_ring().try_push(s->frame.slot);  // the free ring holds every slot
    in_->pop();
    return Step::kWorked;
  }
  EchoBatchMsg* m = out_->claim();
  if (m == nullptr) return Step::kIdle;  // back-projector's pop rings us
  const TimeNs t0 = monotonic_ns();
  counters_.count_in();
  FrameHeader& h = m->header;
  h = frame_header_of(*s);
  h.count = filter_->process(pool_->slot(s->frame.slot), m->echoes, &stats_);
  if (stats_.looked_past)
    looked_past_.store(looked_past_.load(std::memory_order_relaxed) + stats_.looked_past,
                       std::memory_order_relaxed);
  (void)pool_->free_ring().try_push(s->frame.slot);
  in_->pop();
  if (h.count == 0) {
    counters_.count_drop(no_echo_);
  } else {
    h.trace.echoed_ns = monotonic_ns();
    out_->publish();
    counters_.count_out();
  }
  counters_.service.record(monotonic_ns() - t0);
  return Step::kWorked;
}

}  // namespace echosight
