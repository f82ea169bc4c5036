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
  m->count = filter_->process(pool_->slot(s->frame.slot), m->echoes, &stats_);
  m->frame_seq = s->frame.seq;
  m->t_capture_ns = s->frame.t_capture_ns;
  m->t_ready_ns = s->t_ready_ns;
  m->trace = FrameTrace{};
  m->trace.grabbed_ns = s->frame.t_grabbed_ns;
  m->trace.synced_ns = s->t_synced_ns;
  for (int i = 0; i < 3; ++i) m->tracked_to_base_position_m[i] = s->tracked_to_base_position_m[i];
  for (int i = 0; i < 4; ++i) m->tracked_to_base_xyzw[i] = s->tracked_to_base_xyzw[i];
  (void)pool_->free_ring().try_push(s->frame.slot);
  in_->pop();
  if (m->count == 0) {
    counters_.count_drop(no_echo_);
  } else {
    m->trace.echoed_ns = monotonic_ns();
    out_->publish();
    counters_.count_out();
  }
  counters_.service.record(monotonic_ns() - t0);
  return Step::kWorked;
}

}  // namespace echosight
