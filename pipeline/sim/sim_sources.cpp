#include "pipeline/sim/sim_sources.h"

#include <algorithm>
#include <cmath>

#include "pipeline/geometry/rigid.h"
#include "pipeline/sim/sim_random.h"

namespace echosight {

SimFrameSource::SimFrameSource(std::shared_ptr<const Simulation> sim)
    : sim_(std::move(sim)),
      grab_(sim_),
      video_delay_ns_(static_cast<TimeNs>(std::llround(sim_->config().video_delay_s * 1e9))) {}

FrameSource::ReadResult SimFrameSource::read(std::uint8_t* dst, FrameInfo* info) noexcept {
  while (next_ < sim_->frame_count() && sim_->frame_dropped(next_)) ++next_;  // lost frames
  if (next_ >= sim_->frame_count()) return ReadResult::kEnd;
  const std::uint64_t k = next_++;
  const TimeNs t = sim_->frame_time_ns(k);
  // The scene at t exactly as the stamp says (before the delay), so frame and pose clocks agree
  // to the nanosecond.
  grab_.grab(k, dst);
  info->t_capture_ns = shift_ns_ + t + video_delay_ns_;
  info->source_index = k;
  info->reject = FrameReject::kNone;
  return ReadResult::kFrame;
}

std::uint64_t SimFrameSource::skip_before(TimeNs t_capture_ns) noexcept {
  std::uint64_t skipped = 0;
  while (next_ < sim_->frame_count() &&
         shift_ns_ + sim_->frame_time_ns(next_) + video_delay_ns_ < t_capture_ns) {
    if (!sim_->frame_dropped(next_)) ++skipped;
    ++next_;
  }
  return skipped;
}

SimPoseSource::SimPoseSource(std::shared_ptr<const Simulation> sim) : sim_(std::move(sim)) {}

void SimPoseSource::sample(std::uint64_t k, PoseSample* out) const noexcept {
  const SimConfig& c = sim_->config();
  const TimeNs t = sim_->pose_time_ns(k);
  Eigen::Isometry3d pose = sim_->trajectory().flange_to_base(seconds_from_ns(t));
  TimeNs stamp = t;
  if (c.noise) {
    namespace rnd = sim_random;
    const SimPoseNoiseConfig& n = c.pose_noise;
    auto g = [&](std::uint64_t stream, std::uint64_t axis) {
      return rnd::gaussian(rnd::hash(c.seed, stream, k, axis));
    };
    Eigen::Vector3d dp(g(rnd::kPoseNoise, 0), g(rnd::kPoseNoise, 1), g(rnd::kPoseNoise, 2));
    Eigen::Vector3d dr(g(rnd::kPoseNoise, 3), g(rnd::kPoseNoise, 4), g(rnd::kPoseNoise, 5));
    dr *= n.rotation_sigma_rad;
    pose.translation() += n.position_sigma_m * dp;
    const double angle = dr.norm();
    if (angle > 0)
      pose.linear() = Eigen::AngleAxisd(angle, dr / angle).toRotationMatrix() * pose.linear();
    if (k > 0) {
      const double j = std::clamp(g(rnd::kStampJitter, 0), -3.0, 3.0) * n.stamp_jitter_s;
      stamp += static_cast<TimeNs>(std::llround(j * 1e9));
    }
  }
  out->t_sample_ns = stamp;
  out->t_published_ns = stamp;
  out->seq = k;
  to_arrays(pose, out->position_m, out->orientation_xyzw);
}

PoseSource::ReadResult SimPoseSource::read(PoseSample* out, PoseReject* why,
                                           std::uint64_t* where) noexcept {
  if (next_ >= sim_->pose_count()) return ReadResult::kEnd;
  const std::uint64_t k = next_++;
  sample(k, out);
  out->t_sample_ns += shift_ns_;
  out->t_published_ns += shift_ns_;
  if (why) *why = PoseReject::kNone;
  if (where) *where = k;
  return ReadResult::kPose;
}

}  // namespace echosight
