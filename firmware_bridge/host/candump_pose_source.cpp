#include "firmware_bridge/host/candump_pose_source.h"

#include <cstdio>

#include "firmware_bridge/host/candump_log.h"

namespace echosight::can {

CandumpPoseSource::CandumpPoseSource(const std::string& path,
                                     const ClockOffsetEstimator::Params& clock)
    : link_(std::make_unique<BridgeLink>(clock)) {
  CandumpReader reader(path);
  LogRecord r;
  BridgeLink::Entry e;
  while (true) {
    const CandumpReader::Result res = reader.next(&r);
    if (res == CandumpReader::Result::kEnd) break;
    if (res == CandumpReader::Result::kBad) {
      if (malformed_lines_++ == 0)
        first_error_ = path + ":" + std::to_string(reader.line()) + ": " + reader.error();
      continue;
    }
    link_->handle(r.frame, r.t_ns);
    while (link_->pop(&e)) entries_.push_back(e);
  }
}

std::optional<TimeNs> CandumpPoseSource::first_timestamp_ns() const {
  for (const auto& e : entries_)
    if (e.result == ReadResult::kPose) return e.pose.t_sample_ns;
  return std::nullopt;
}

PoseSource::ReadResult CandumpPoseSource::read(PoseSample* out, PoseReject* why,
                                               std::uint64_t* where) noexcept {
  if (next_ >= entries_.size()) return ReadResult::kEnd;
  const BridgeLink::Entry& e = entries_[next_++];
  if (e.result == ReadResult::kRejected) {
    *why = e.why;
    if (where) *where = e.where;
    return ReadResult::kRejected;
  }
  *out = e.pose;
  out->t_sample_ns += shift_ns_;
  out->t_published_ns += shift_ns_;
  return ReadResult::kPose;
}

std::vector<std::pair<std::string, std::uint64_t>> CandumpPoseSource::source_counters() const {
  auto v = link_->counters();
  v.emplace_back("malformed_lines", malformed_lines_);
  return v;
}

}  // namespace echosight::can
