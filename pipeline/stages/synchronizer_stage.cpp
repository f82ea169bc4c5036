#include "pipeline/stages/synchronizer_stage.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>

namespace echosight {

const char* sync_drop_name(SyncDrop d) {
  switch (d) {
    case SyncDrop::kNone:
      return "none";
    case SyncDrop::kNoPoseInTime:
      return "no_pose_in_time";
    case SyncDrop::kPoseGap:
      return "pose_gap";
    case SyncDrop::kBeforeFirstPose:
      return "before_first_pose";
    case SyncDrop::kPosesEnded:
      return "poses_ended";
    case SyncDrop::kOverload:
      return "overload";
  }
  return "unknown";
}

void interpolate_pose(const PoseSample& a, const PoseSample& b, TimeNs t, double position_m[3],
                      double xyzw[4]) noexcept {
  const TimeNs span = b.t_sample_ns - a.t_sample_ns;
  const double f =
      span > 0 ? static_cast<double>(t - a.t_sample_ns) / static_cast<double>(span) : 0.0;
  for (int i = 0; i < 3; ++i)
    position_m[i] = a.position_m[i] + f * (b.position_m[i] - a.position_m[i]);
  const Eigen::Quaterniond qa(a.orientation_xyzw[3], a.orientation_xyzw[0], a.orientation_xyzw[1],
                              a.orientation_xyzw[2]);
  const Eigen::Quaterniond qb(b.orientation_xyzw[3], b.orientation_xyzw[0], b.orientation_xyzw[1],
                              b.orientation_xyzw[2]);
  const Eigen::Quaterniond q = qa.slerp(f, qb).normalized();  // slerp takes the short arc
  xyzw[0] = q.x();
  xyzw[1] = q.y();
  xyzw[2] = q.z();
  xyzw[3] = q.w();
}

SynchronizerStage::SynchronizerStage(const SyncParams& params, SpscRing<FrameMsg>* frames,
                                     SpscRing<PoseSample>* poses, SpscRing<SyncedFrameMsg>* out,
                                     bool frames_live, bool poses_live)
    : Stage("synchronizer"),
      params_(params),
      offset_ns_(ns_from_seconds(params.time_offset_s)),
      max_gap_ns_(ns_from_seconds(params.max_gap_s)),
      max_wait_ns_(ns_from_seconds(params.max_wait_s)),
      frames_(frames),
      poses_(poses),
      out_(out),
      frames_live_(frames_live),
      poses_live_(poses_live),
      history_(new PoseSample[static_cast<std::size_t>(params.history)]),
      cap_(static_cast<std::size_t>(params.history)) {
  for (int d = 1; d <= static_cast<int>(SyncDrop::kOverload); ++d)
    reason_[d] = counters_.add_reason(sync_drop_name(static_cast<SyncDrop>(d)));
}

void SynchronizerStage::pull_poses(const FrameMsg* pending, TimeNs t_pose) noexcept {
  while (PoseSample* p = poses_->front()) {
    bool take = count_ < cap_;
    if (!take && pending != nullptr && hist(count_ - 1).t_sample_ns < t_pose) take = true;
    if (!take && poses_live_ && poses_->size() * 2 > poses_->capacity()) take = true;
    if (!take) break;
    if (count_ == cap_) {  // evict the oldest: no pending frame needs it any more
      head_ = (head_ + 1) % cap_;
      --count_;
    }
    history_[(head_ + count_) % cap_] = *p;
    ++count_;
    poses_->pop();
  }
}

SynchronizerStage::Bracket SynchronizerStage::bracket(TimeNs t, const PoseSample** a,
                                                      const PoseSample** b) const noexcept {
  if (count_ == 0 || hist(count_ - 1).t_sample_ns < t) return Bracket::kWait;
  if (hist(0).t_sample_ns > t) return Bracket::kBefore;
  // Binary search for the first pose with time >= t (exists: the newest is).
  std::size_t lo = 0, hi = count_ - 1;
  while (lo < hi) {
    const std::size_t mid = (lo + hi) / 2;
    if (hist(mid).t_sample_ns >= t)
      hi = mid;
    else
      lo = mid + 1;
  }
  *b = &hist(lo);
  *a = lo > 0 ? &hist(lo - 1) : &hist(lo);
  if ((*b)->t_sample_ns - (*a)->t_sample_ns > max_gap_ns_) return Bracket::kGap;
  return Bracket::kOk;
}

bool SynchronizerStage::emit(const FrameMsg& f, TimeNs t_pose, SyncDrop drop, const PoseSample* a,
                             const PoseSample* b) noexcept {
  SyncedFrameMsg* m = out_->claim();
  if (m == nullptr) return false;
  m->frame = f;
  m->t_pose_ns = t_pose;
  m->drop = drop;
  if (drop == SyncDrop::kNone) {
    m->t_ready_ns = std::max(f.t_grabbed_ns, b->t_published_ns);
    interpolate_pose(*a, *b, t_pose, m->tracked_to_base_position_m, m->tracked_to_base_xyzw);
  } else {
    m->t_ready_ns = 0;
  }
  m->t_synced_ns = monotonic_ns();
  out_->publish();
  return true;
}

Stage::Step SynchronizerStage::step() noexcept {
  idle_wait_ = 20'000'000;
  FrameMsg* f = frames_->front();
  const TimeNs t_pose = f ? f->t_capture_ns + offset_ns_ : 0;
  pull_poses(f, t_pose);
  if (f == nullptr) return frames_->drained() ? Step::kFinished : Step::kIdle;

  const TimeNs t0 = monotonic_ns();
  SyncDrop drop = SyncDrop::kNone;
  const PoseSample *a = nullptr, *b = nullptr;
  if (frames_live_ && params_.overload_backlog > 0 &&
      frames_->size() > static_cast<std::size_t>(params_.overload_backlog)) {
    drop = SyncDrop::kOverload;
  } else {
    switch (bracket(t_pose, &a, &b)) {
      case Bracket::kOk:
        break;
      case Bracket::kBefore:
        drop = SyncDrop::kBeforeFirstPose;
        break;
      case Bracket::kGap:
        drop = SyncDrop::kPoseGap;
        break;
      case Bracket::kWait: {
        if (poses_->drained()) {
          drop = SyncDrop::kPosesEnded;
          break;
        }
        const TimeNs deadline = f->t_grabbed_ns + max_wait_ns_;
        if (t0 >= deadline) {
          drop = SyncDrop::kNoPoseInTime;
          break;
        }
        idle_wait_ = std::min<TimeNs>(deadline - t0, 20'000'000);
        return Step::kIdle;  // a pose push or the deadline wakes us
      }
    }
  }
  if (!emit(*f, t_pose, drop, a, b)) return Step::kIdle;  // echo filter's pop rings us
  frames_->pop();
  counters_.count_in();
  if (drop == SyncDrop::kNone)
    counters_.count_out();
  else
    counters_.count_drop(reason_[static_cast<int>(drop)]);
  counters_.service.record(monotonic_ns() - t0);
  return Step::kWorked;
}

}  // namespace echosight
