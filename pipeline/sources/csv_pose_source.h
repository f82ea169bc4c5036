#pragma once
// CsvPoseSource: a pose log `poses.csv` with lines `t_ns,x,y,z,qx,qy,qz,qw`
// (t_ns: CLOCK_MONOTONIC nanoseconds of the recording machine, or any monotonic ns clock shared
// with the frames' t_ns; x y z: TrackedToBase translation in metres; qx qy qz qw: TrackedToBase
// rotation, unit quaternion). An optional header line starting with "t_ns" and lines starting
// with '#' are skipped. A malformed line is rejected (counted, with its line number) and the
// rest of the file still plays. See docs/file-formats.md.
#include <cstdio>
#include <string>

#include "pipeline/sources/pose_source.h"

namespace echosight {

class CsvPoseSource final : public PoseSource {
 public:
  explicit CsvPoseSource(const std::string& path);  // throws if the file cannot be opened
  ~CsvPoseSource() override;
  const char* name() const override { return "csv"; }
  std::optional<TimeNs> first_timestamp_ns() const override { return first_t_; }
  ReadResult read(PoseSample* out, PoseReject* why, std::uint64_t* where) noexcept override;

  // Parses one line; false if malformed. Exposed for tests.
  static bool parse_line(const char* line, PoseSample* out) noexcept;

 private:
  std::FILE* f_ = nullptr;
  std::string path_;
  std::optional<TimeNs> first_t_;
  std::uint64_t line_no_ = 0;
  std::uint64_t seq_ = 0;
  char buf_[512];
};

}  // namespace echosight
