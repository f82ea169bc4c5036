#include "pipeline/calib/pose_track.h"

#include <algorithm>

#include "pipeline/runtime/clock.h"

namespace echosight {

PoseTrack::PoseTrack(const std::vector<PoseSample>& samples) {
  std::vector<const PoseSample*> order;
  order.reserve(samples.size());
  for (const PoseSample& s : samples) order.push_back(&s);
  std::stable_sort(order.begin(), order.end(), [](const PoseSample* a, const PoseSample* b) {
    return a->t_sample_ns < b->t_sample_ns;
  });
  for (const PoseSample* s : order) {
    const double t = seconds_from_ns(s->t_sample_ns);
    if (!t_s_.empty() && t <= t_s_.back()) continue;
    Eigen::Quaterniond q(s->orientation_xyzw[3], s->orientation_xyzw[0], s->orientation_xyzw[1],
                         s->orientation_xyzw[2]);
    if (!(q.norm() > 0.5)) continue;
    q.normalize();
    if (!q_.empty() && q_.back().dot(q) < 0) q.coeffs() = -q.coeffs();  // the short way round
    t_s_.push_back(t);
    p_.emplace_back(s->position_m[0], s->position_m[1], s->position_m[2]);
    q_.push_back(q);
  }
}

bool PoseTrack::at(double t, Eigen::Isometry3d* out, double max_gap_s) const noexcept {
  if (t_s_.size() < 2 || t < t_s_.front() || t > t_s_.back()) return false;
  std::size_t k =
      static_cast<std::size_t>(std::upper_bound(t_s_.begin(), t_s_.end(), t) - t_s_.begin());
  if (k >= t_s_.size()) k = t_s_.size() - 1;
  if (k == 0) k = 1;
  const double dt = t_s_[k] - t_s_[k - 1];
  if (dt > max_gap_s) return false;
  const double a = (t - t_s_[k - 1]) / dt;
  out->setIdentity();
  out->linear() = q_[k - 1].slerp(a, q_[k]).toRotationMatrix();
  out->translation() = p_[k - 1] + a * (p_[k] - p_[k - 1]);
  return true;
}

double PoseTrack::position_spread_m() const {
  if (p_.empty()) return 0;
  Eigen::Vector3d m = Eigen::Vector3d::Zero();
  for (const auto& p : p_) m += p;
  m /= static_cast<double>(p_.size());
  double worst = 0;
  for (const auto& p : p_) worst = std::max(worst, (p - m).norm());
  return worst;
}

double PoseTrack::rotation_spread_rad() const {
  double worst = 0;
  for (const auto& q : q_) worst = std::max(worst, q_.front().angularDistance(q));
  return worst;
}

}  // namespace echosight
