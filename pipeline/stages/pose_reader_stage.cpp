#include "pipeline/stages/pose_reader_stage.h"

#include <time.h>

#include <cmath>

namespace echosight {

PoseReaderStage::PoseReaderStage(PoseSource* source, SpscRing<PoseSample>* out, bool pace,
                                 const std::atomic<bool>* stop)
    : Stage("pose_reader"), source_(source), out_(out), pace_(pace), stop_(stop) {
  for (int r = 1; r < static_cast<int>(PoseReject::kCount); ++r)
    reason_[r] = counters_.add_reason(pose_reject_name(static_cast<PoseReject>(r)));
}

PoseReject PoseReaderStage::validate(const PoseSample& p, TimeNs last_t) noexcept {
  const double* v = p.position_m;
  const double* q = p.orientation_xyzw;
  for (int i = 0; i < 3; ++i)
    if (!std::isfinite(v[i])) return PoseReject::kNonFinite;
  for (int i = 0; i < 4; ++i)
    if (!std::isfinite(q[i])) return PoseReject::kNonFinite;
  const double n = std::sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
  if (std::fabs(n - 1.0) > 1e-3) return PoseReject::kBadQuaternion;
  if (p.t_sample_ns < last_t) return PoseReject::kOutOfOrder;
  if (p.t_sample_ns == last_t) return PoseReject::kDuplicate;
  return PoseReject::kNone;
}

Stage::Step PoseReaderStage::step() noexcept {
  if (stop_->load(std::memory_order_acquire)) return Step::kFinished;
  if (!holding_) {
    PoseReject why = PoseReject::kNone;
    std::uint64_t where = 0;
    const TimeNs t0 = monotonic_ns();
    const PoseSource::ReadResult r = source_->read(&held_, &why, &where);
    if (r == PoseSource::ReadResult::kEnd) return Step::kFinished;
    if (r == PoseSource::ReadResult::kRetry) return Step::kIdle;
    counters_.count_in();
    counters_.service.record(monotonic_ns() - t0);
    if (r == PoseSource::ReadResult::kRejected) {
      counters_.count_drop(reason_[static_cast<int>(why)]);
      last_where_.store(where, std::memory_order_relaxed);
      return Step::kWorked;
    }
    why = validate(held_, last_t_);
    if (why != PoseReject::kNone) {
      counters_.count_drop(reason_[static_cast<int>(why)]);
      last_where_.store(held_.seq, std::memory_order_relaxed);
      return Step::kWorked;
    }
    if (tap_) {
      raw_ = held_;
      tap_pending_ = true;
    }
    double* q = held_.orientation_xyzw;
    const double n = std::sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
    for (int i = 0; i < 4; ++i) q[i] /= n;
    last_t_ = held_.t_sample_ns;
    holding_ = true;
    if (pace_ && !source_->is_live() && held_.t_sample_ns > monotonic_ns()) {
      timespec ts{static_cast<time_t>(held_.t_sample_ns / kNsPerSecond),
                  static_cast<long>(held_.t_sample_ns % kNsPerSecond)};
      while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr) != 0 &&
             !stop_->load(std::memory_order_relaxed)) {
      }
    }
  }
  if (tap_pending_) {
    raw_.t_published_ns = monotonic_ns();
    if (!tap_->ring.try_push(raw_)) {
      if (tap_->lossless) return Step::kIdle;  // the recorder's pop rings us
      tap_->missed.fetch_add(1, std::memory_order_relaxed);
    }
    tap_pending_ = false;
  }
  held_.t_published_ns = monotonic_ns();
  if (!out_->try_push(held_)) return Step::kIdle;  // the synchronizer's pop rings us
  holding_ = false;
  counters_.count_out();
  return Step::kWorked;
}

}  // namespace echosight
