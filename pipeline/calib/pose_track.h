#pragma once
// PoseTrack: a recorded pose stream (TrackedToBase, e.g. FlangeToBase) as a function of time,
// for the calibration: positions interpolated linearly, orientations by slerp between the two
// poses around t. Built once from the samples (sorted by time; samples with the same or an
// older stamp than the previous one are dropped), then read-only.
//
// Contract: tool code; the constructor allocates; at() is const, allocation-free, noexcept.
#include <Eigen/Geometry>
#include <vector>

#include "pipeline/messages/pose_sample.h"

namespace echosight {

class PoseTrack {
 public:
  PoseTrack() = default;
  explicit PoseTrack(const std::vector<PoseSample>& samples);

  // The pose at t_s (seconds on the samples' clock); false outside [first, last] or when the
  // two poses around t_s are more than max_gap_s apart (a hole in the record).
  bool at(double t_s, Eigen::Isometry3d* out, double max_gap_s = 0.1) const noexcept;

  std::size_t size() const { return t_s_.size(); }
  double first_s() const { return t_s_.empty() ? 0 : t_s_.front(); }
  double last_s() const { return t_s_.empty() ? 0 : t_s_.back(); }
  // How far the poses stray from their mean position (metres, the largest distance) and from
  // the first orientation (radians, the largest angle): a track that never moves has both ~0.
  double position_spread_m() const;
  double rotation_spread_rad() const;

 private:
  std::vector<double> t_s_;
  std::vector<Eigen::Vector3d> p_;
  std::vector<Eigen::Quaterniond> q_;
};

}  // namespace echosight
