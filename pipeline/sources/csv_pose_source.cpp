#include "pipeline/sources/csv_pose_source.h"

#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <stdexcept>

namespace echosight {

CsvPoseSource::CsvPoseSource(const std::string& path) : path_(path) {
  f_ = std::fopen(path.c_str(), "r");
  if (f_ == nullptr)
    throw std::runtime_error(path + ": cannot open pose log: " + std::strerror(errno));
  // First timestamp for the run's time base: the first line that parses.
  while (std::fgets(buf_, sizeof buf_, f_)) {
    PoseSample p;
    if (parse_line(buf_, &p)) {
      first_t_ = p.t_sample_ns;
      break;
    }
  }
  std::rewind(f_);
}

CsvPoseSource::~CsvPoseSource() {
  if (f_) std::fclose(f_);
}

bool CsvPoseSource::parse_line(const char* line, PoseSample* out) noexcept {
  const char* p = line;
  char* end = nullptr;
  errno = 0;
  const long long t = std::strtoll(p, &end, 10);
  if (end == p || errno == ERANGE || *end != ',') return false;
  out->t_sample_ns = t;
  p = end + 1;
  double v[7];
  for (int i = 0; i < 7; ++i) {
    v[i] = std::strtod(p, &end);
    if (end == p) return false;
    p = end;
    while (*p == ' ' || *p == '\t') ++p;
    if (i < 6) {
      if (*p != ',') return false;
      ++p;
    }
  }
  while (*p == ' ' || *p == '\t' || *p == '\r' || *p == '\n') ++p;
  if (*p != '\0') return false;  // trailing garbage or extra columns
  for (int i = 0; i < 3; ++i) out->position_m[i] = v[i];
  for (int i = 0; i < 4; ++i) out->orientation_xyzw[i] = v[3 + i];
  return true;
}

PoseSource::ReadResult CsvPoseSource::read(PoseSample* out, PoseReject* why,
                                           std::uint64_t* where) noexcept {
  for (;;) {
    if (!std::fgets(buf_, sizeof buf_, f_)) return ReadResult::kEnd;
    ++line_no_;
    const std::size_t len = std::strlen(buf_);
    if (len == sizeof buf_ - 1 && buf_[len - 1] != '\n') {
      // An overlong line: skip the rest of it and reject it as a whole.
      int c;
      while ((c = std::fgetc(f_)) != EOF && c != '\n') {
      }
      *why = PoseReject::kMalformed;
      if (where) *where = line_no_;
      return ReadResult::kRejected;
    }
    const char* s = buf_;
    while (*s == ' ' || *s == '\t') ++s;
    if (*s == '\0' || *s == '\n' || *s == '\r' || *s == '#') continue;
    if (std::strncmp(s, "t_ns", 4) == 0) continue;  // header
    if (!parse_line(s, out)) {
      *why = PoseReject::kMalformed;
      if (where) *where = line_no_;
      return ReadResult::kRejected;
    }
    out->t_sample_ns += shift_ns_;
    out->seq = seq_++;
    return ReadResult::kPose;
  }
}

}  // namespace echosight
