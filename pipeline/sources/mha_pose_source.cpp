#include "pipeline/sources/mha_pose_source.h"

#include <Eigen/Geometry>
#include <Eigen/SVD>
#include <algorithm>
#include <stdexcept>

#include "pipeline/sources/mha_frame_source.h"

namespace echosight {

namespace {

std::string join(const std::vector<std::string>& names) {
  if (names.empty()) return "none";
  std::string s;
  for (const auto& n : names) s += (s.empty() ? "" : ", ") + n;
  return s;
}

PoseReject reject_for(MhaTransform::State s) {
  switch (s) {
    case MhaTransform::State::kOk:
      return PoseReject::kNone;
    case MhaTransform::State::kInvalid:
      return PoseReject::kInvalid;
    case MhaTransform::State::kNonFinite:
      return PoseReject::kNonFinite;
    case MhaTransform::State::kMissing:
    case MhaTransform::State::kMalformed:
      break;
  }
  return PoseReject::kMalformed;
}

// The 4x4 as a rigid transform (rotation re-orthonormalised, translation still in mm), or a
// reject reason.
PoseReject to_rigid(const Eigen::Matrix4d& m, double max_scale_error, Eigen::Isometry3d* out) {
  if (!m.allFinite()) return PoseReject::kNonFinite;
  const Eigen::RowVector4d bottom(0, 0, 0, 1);
  if ((m.row(3) - bottom).cwiseAbs().maxCoeff() > 1e-6) return PoseReject::kMalformed;
  Eigen::Matrix3d r;
  if (!mha_nearest_rotation(m.topLeftCorner<3, 3>(), max_scale_error, &r))
    return PoseReject::kMalformed;
  out->setIdentity();
  out->linear() = r;
  out->translation() = m.topRightCorner<3, 1>();
  return PoseReject::kNone;
}

}  // namespace

bool mha_nearest_rotation(const Eigen::Matrix3d& m, double max_scale_error, Eigen::Matrix3d* r) {
  if (!m.allFinite()) return false;
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(m, Eigen::ComputeFullU | Eigen::ComputeFullV);
  const Eigen::Vector3d s = svd.singularValues();
  if ((s.array() - 1.0).abs().maxCoeff() > max_scale_error) return false;
  const Eigen::Matrix3d q = svd.matrixU() * svd.matrixV().transpose();
  if (q.determinant() < 0) return false;  // a mirror is not a pose
  *r = q;
  return true;
}

MhaPoseSource::MhaPoseSource(const std::string& path, MhaPoseOptions options)
    : options_(std::move(options)) {
  build(MhaSequence(path));
}

MhaPoseSource::MhaPoseSource(const MhaSequence& seq, MhaPoseOptions options)
    : options_(std::move(options)) {
  build(seq);
}

void MhaPoseSource::build(const MhaSequence& seq) {
  const std::size_t n = seq.frame_count();
  const bool use_ref = !options_.reference.empty();
  // A name that no frame has is a configuration error, not n rejected poses.
  bool any_tool = false, any_ref = false;
  for (std::size_t i = 0; i < n; ++i) {
    any_tool |= seq.transform_lookup(i, options_.tool).state != MhaTransform::State::kMissing;
    if (use_ref)
      any_ref |= seq.transform_lookup(i, options_.reference).state != MhaTransform::State::kMissing;
  }
  if (n > 0 && !any_tool)
    throw std::runtime_error(seq.path() + ": no frame has a " + options_.tool +
                             "Transform (transforms in the file: " + join(seq.transform_names()) +
                             ")");
  if (n > 0 && use_ref && !any_ref)
    throw std::runtime_error(seq.path() + ": no frame has a " + options_.reference +
                             "Transform (transforms in the file: " + join(seq.transform_names()) +
                             "); set the reference to \"\" to use " + options_.tool + " as-is");

  entries_.resize(n);
  for (std::size_t i = 0; i < n; ++i) {
    Entry& e = entries_[i];
    e.sample.t_sample_ns = mha_seconds_to_ns(seq.timestamp(i));
    e.sample.seq = i;
    first_t_ = first_t_ ? std::min(*first_t_, e.sample.t_sample_ns) : e.sample.t_sample_ns;

    const MhaTransform tool = seq.transform_lookup(i, options_.tool);
    if ((e.reject = reject_for(tool.state)) != PoseReject::kNone) continue;
    Eigen::Isometry3d pose;
    if ((e.reject = to_rigid(tool.matrix, options_.max_scale_error, &pose)) != PoseReject::kNone)
      continue;
    if (use_ref) {
      const MhaTransform ref = seq.transform_lookup(i, options_.reference);
      if ((e.reject = reject_for(ref.state)) != PoseReject::kNone) continue;
      Eigen::Isometry3d ref_to_tracker;
      if ((e.reject = to_rigid(ref.matrix, options_.max_scale_error, &ref_to_tracker)) !=
          PoseReject::kNone)
        continue;
      pose = ref_to_tracker.inverse(Eigen::Isometry) * pose;  // ToolToReference
    }
    const Eigen::Vector3d t_m = pose.translation() * 1e-3;  // PLUS writes mm
    Eigen::Quaterniond q(pose.linear());
    q.normalize();
    if (q.w() < 0) q.coeffs() = -q.coeffs();  // one sign for a rotation: deterministic output
    for (int k = 0; k < 3; ++k) e.sample.position_m[k] = t_m[k];
    e.sample.orientation_xyzw[0] = q.x();
    e.sample.orientation_xyzw[1] = q.y();
    e.sample.orientation_xyzw[2] = q.z();
    e.sample.orientation_xyzw[3] = q.w();
  }
}

std::size_t MhaPoseSource::rejected_count(PoseReject why) const {
  return static_cast<std::size_t>(std::count_if(entries_.begin(), entries_.end(),
                                                [&](const Entry& e) { return e.reject == why; }));
}

PoseSource::ReadResult MhaPoseSource::read(PoseSample* out, PoseReject* why,
                                           std::uint64_t* where) noexcept {
  if (next_ >= entries_.size()) return ReadResult::kEnd;
  const std::size_t i = next_++;
  const Entry& e = entries_[i];
  if (e.reject != PoseReject::kNone) {
    *why = e.reject;
    if (where) *where = i;
    return ReadResult::kRejected;
  }
  *out = e.sample;
  out->t_sample_ns += shift_ns_;  // t_published_ns is the pose reader stage's to set
  return ReadResult::kPose;
}

}  // namespace echosight
