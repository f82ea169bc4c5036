#include "pipeline/stages/grabber_stage.h"

#include <time.h>

#include <cstring>

namespace echosight {

GrabberStage::GrabberStage(FrameSource* source, FramePool* pool, SpscRing<FrameMsg>* out, bool pace,
                           const std::atomic<bool>* stop, std::uint8_t* scratch)
    : Stage("grabber"),
      source_(source),
      pool_(pool),
      out_(out),
      pace_(pace),
      stop_(stop),
      scratch_(scratch) {
  for (int r = 1; r < static_cast<int>(FrameReject::kCount); ++r)
    reject_reason_[r] = counters_.add_reason(frame_reject_name(static_cast<FrameReject>(r)));
  no_buffer_ = counters_.add_reason("no_buffer");
}

void GrabberStage::note_index(std::uint64_t index) noexcept {
  if (have_index_ && index > next_index_)
    gaps_.store(gaps_.load(std::memory_order_relaxed) + (index - next_index_),
                std::memory_order_relaxed);
  have_index_ = true;
  next_index_ = index + 1;
}

Stage::Step GrabberStage::step() noexcept {
  if (stop_->load(std::memory_order_acquire)) return Step::kFinished;
  std::uint32_t* free_slot = pool_->free_ring().front();
  if (free_slot == nullptr && !source_->is_live()) return Step::kIdle;  // echo filter rings us
  // A lossless recording holds a replay back until the recorder has a copy buffer free.
  for (int i = 0; i < n_taps_; ++i)
    if (taps_[i]->lossless && taps_[i]->copies.free_ring().front() == nullptr) return Step::kIdle;

  std::uint8_t* dst = free_slot ? pool_->slot(*free_slot) : scratch_;
  FrameInfo info;
  const TimeNs t0 = monotonic_ns();
  const FrameSource::ReadResult r = source_->read(dst, &info);
  switch (r) {
    case FrameSource::ReadResult::kEnd:
      ended_.store(true, std::memory_order_release);
      return Step::kFinished;
    case FrameSource::ReadResult::kRetry:
      return Step::kIdle;
    case FrameSource::ReadResult::kRejected:
      note_index(info.source_index);
      counters_.count_in();
      counters_.count_drop(reject_reason_[static_cast<int>(info.reject)]);
      return Step::kWorked;
    case FrameSource::ReadResult::kFrame:
      break;
  }
  note_index(info.source_index);
  counters_.count_in();
  counters_.service.record(monotonic_ns() - t0);  // the read, not the pacing sleep
  if (info.t_capture_ns <= last_t_) {
    counters_.count_drop(reject_reason_[static_cast<int>(FrameReject::kBadTimestamp)]);
    return Step::kWorked;
  }
  last_t_ = info.t_capture_ns;
  if (free_slot == nullptr) {
    counters_.count_drop(no_buffer_);
    return Step::kWorked;
  }
  if (pace_ && !source_->is_live()) {
    // Replay at the scanner's rate: hold the frame until its (shifted) capture time.
    if (info.t_capture_ns > monotonic_ns()) {
      timespec ts{static_cast<time_t>(info.t_capture_ns / kNsPerSecond),
                  static_cast<long>(info.t_capture_ns % kNsPerSecond)};
      while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr) != 0 &&
             !stop_->load(std::memory_order_relaxed)) {
      }
    }
  }
  FrameMsg* m = out_->claim();  // never full: the ring holds at least as many as the pool
  if (m == nullptr) {
    counters_.count_drop(no_buffer_);
    return Step::kWorked;
  }
  m->seq = seq_++;
  m->source_index = info.source_index;
  m->t_capture_ns = info.t_capture_ns;
  m->t_grabbed_ns = monotonic_ns();
  m->slot = *free_slot;
  m->width = static_cast<std::uint16_t>(source_->width());
  m->height = static_cast<std::uint16_t>(source_->height());
  pool_->free_ring().pop();
  const FrameMsg sent = *m;
  out_->publish();
  counters_.count_out();
  // After publishing: the frame is not held up by the copy. Only this thread ever writes a
  // pool slot, so the slot stays as read until the echo filter returns it.
  for (int i = 0; i < n_taps_; ++i) copy_to_tap(taps_[i], sent);
  return Step::kWorked;
}

void GrabberStage::copy_to_tap(FrameRecordTap* tap, const FrameMsg& m) noexcept {
  std::uint32_t* copy = tap->copies.free_ring().front();
  FrameMsg* t = copy ? tap->ring.claim() : nullptr;
  if (t == nullptr) {
    tap->missed.fetch_add(1, std::memory_order_relaxed);
    return;
  }
  std::memcpy(tap->copies.slot(*copy), pool_->slot(m.slot), pool_->bytes_per_frame());
  *t = m;
  t->slot = *copy;
  tap->copies.free_ring().pop();
  tap->ring.publish();
}

}  // namespace echosight
