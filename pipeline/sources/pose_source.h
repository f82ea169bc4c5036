#pragma once
// PoseSource: where TrackedToBase poses come from (simulator, pose CSV, PLUS .mha transforms;
// later the CAN firmware bridge and UR RTDE plug in here).
//
// Contract: as FrameSource. read() is called only from the pose reader thread. Checks that are the
// same for every source (non-finite values, out-of-order, duplicate timestamps, non-unit
// quaternions) are done by the pose reader stage; sources report what only they can see
// (a malformed line, a transform marked invalid).
#include <cstdint>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "pipeline/messages/pose_sample.h"
#include "pipeline/messages/record_taps.h"

namespace echosight {

enum class PoseReject : std::uint8_t {
  kNone = 0,
  kMalformed,      // unparseable record (source-specific: CSV line, metafile field)
  kInvalid,        // the tracker marked the transform invalid (PLUS *TransformStatus != OK)
  kNonFinite,      // NaN or inf in time, position or orientation
  kBadQuaternion,  // norm far from 1
  kOutOfOrder,     // older than the previous accepted pose
  kDuplicate,      // same timestamp as the previous accepted pose
  kCount
};
const char* pose_reject_name(PoseReject r);

class PoseSource {
 public:
  enum class ReadResult { kPose, kRejected, kRetry, kEnd };
  virtual ~PoseSource() = default;

  virtual const char* name() const = 0;
  virtual bool is_live() const { return false; }
  virtual std::optional<TimeNs> first_timestamp_ns() const { return std::nullopt; }
  virtual void set_time_shift(TimeNs shift_ns) { shift_ns_ = shift_ns; }
  // What only this source can count (for a network source: packets, reconnects, late or
  // skipped samples), as (name, value) pairs; summary.json lists them under
  // poses.source_counters. Called from the main thread, may allocate.
  virtual std::vector<std::pair<std::string, std::uint64_t>> source_counters() const { return {}; }
  // Why the source ended before its data did (a damaged recording: where and why), "" when it
  // ended normally. Main thread, after the run.
  virtual std::string end_reason() const { return ""; }
  // Before start: a source that reads a bus (the CAN bridge) copies every frame it receives
  // to the session recorder's tap; false for sources that have none.
  virtual bool set_can_record_tap(CanRecordTap*) { return false; }

  // kPose: *out holds a pose (t_sample_ns shifted onto the run's time base).
  // kRejected: a record was consumed but unusable; *why says why, *where (if not null) gets a
  // record number (line, frame) for the error message.
  virtual ReadResult read(PoseSample* out, PoseReject* why, std::uint64_t* where) noexcept = 0;

 protected:
  TimeNs shift_ns_ = 0;
};

}  // namespace echosight
