#pragma once
// MhaPoseSource: one pose per frame of a PLUS sequence metafile, from its per-frame transforms.
//
// pose = inverse(<reference>ToTracker) * <tool>ToTracker, i.e. ToolToReference (with the
// defaults: ProbeToReference, the pose of the probe in the reference's frame, which is what the
// pipeline calls TrackedToBase). With an empty reference the tool transform is used as-is.
// PLUS writes millimetres and matrices that are only nearly orthonormal: translations are
// converted to metres and rotations re-orthonormalised (nearest rotation, by SVD). A matrix that
// is far from a rotation (a scale, a shear, a mirror) is rejected as kMalformed; a transform
// whose status is not OK as kInvalid; NaN/inf entries as kNonFinite; a missing or unparseable
// field as kMalformed. `where` gets the frame number.
//
// Everything is converted at construction, so read() only copies (no allocation, no parsing).
#include <string>
#include <vector>

#include "pipeline/sources/mha_sequence.h"
#include "pipeline/sources/pose_source.h"

namespace echosight {

struct MhaPoseOptions {
  std::string tool = "ProbeToTracker";
  std::string reference = "ReferenceToTracker";  // "" = use the tool transform as-is
  // Largest |singular value - 1| of a rotation block still accepted as "a rotation with
  // rounding noise" (PLUS files are within ~1e-4).
  double max_scale_error = 0.05;
};

class MhaPoseSource final : public PoseSource {
 public:
  // Throws std::runtime_error if the file cannot be read (see MhaSequence) or if no frame has
  // the tool (or reference) transform at all, naming the transforms the file does have.
  explicit MhaPoseSource(const std::string& path, MhaPoseOptions options = {});
  explicit MhaPoseSource(const MhaSequence& seq, MhaPoseOptions options = {});

  const char* name() const override { return "mha"; }
  std::optional<TimeNs> first_timestamp_ns() const override { return first_t_; }
  ReadResult read(PoseSample* out, PoseReject* why, std::uint64_t* where) noexcept override;

  std::size_t pose_count() const { return entries_.size(); }
  // Poses that read() will reject, by reason (index: PoseReject).
  std::size_t rejected_count(PoseReject why) const;

 private:
  struct Entry {
    PoseSample sample;  // t_sample_ns unshifted
    PoseReject reject = PoseReject::kNone;
  };
  void build(const MhaSequence& seq);

  MhaPoseOptions options_;
  std::vector<Entry> entries_;
  std::optional<TimeNs> first_t_;
  std::size_t next_ = 0;
};

// The nearest rotation to m (SVD), or false if m is not within max_scale_error of one
// (or is a reflection). Exposed for tests.
bool mha_nearest_rotation(const Eigen::Matrix3d& m, double max_scale_error, Eigen::Matrix3d* r);

}  // namespace echosight
