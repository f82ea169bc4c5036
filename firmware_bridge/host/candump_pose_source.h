#pragma once
// CandumpPoseSource: probe poses replayed from a candump log of the bridge's traffic
// (host/candump_log.h; `echosight-bridge-sim --log`, or `candump -L can0` on the rig).
// The whole log is decoded at open, through the same BridgeLink as the live source, with each
// line's stamp as the receive time: poses land on the recorder's clock, frame-sync pulses in
// the trigger table. A malformed line is counted (malformed_lines, first_error()) and skipped.
// read() replays the decoded poses and rejections (replay: set_time_shift applies to both the
// poses and the triggers, see TriggeredFrameSource).
//
// Contract: constructor on the main thread (throws std::runtime_error naming the file when it
// cannot be read); read() allocation-free.
#include <memory>
#include <string>
#include <vector>

#include "firmware_bridge/host/bridge_link.h"
#include "pipeline/sources/pose_source.h"

namespace echosight::can {

class CandumpPoseSource final : public PoseSource {
 public:
  explicit CandumpPoseSource(const std::string& path,
                             const ClockOffsetEstimator::Params& clock = {});

  const char* name() const override { return "candump"; }
  bool is_live() const override { return false; }
  std::optional<TimeNs> first_timestamp_ns() const override;
  ReadResult read(PoseSample* out, PoseReject* why, std::uint64_t* where) noexcept override;
  std::vector<std::pair<std::string, std::uint64_t>> source_counters() const override;

  std::shared_ptr<TriggerTable> triggers() const { return link_->triggers(); }
  std::uint64_t malformed_lines() const { return malformed_lines_; }
  const std::string& first_error() const { return first_error_; }
  std::size_t size() const { return entries_.size(); }

 private:
  std::unique_ptr<BridgeLink> link_;
  std::vector<BridgeLink::Entry> entries_;
  std::size_t next_ = 0;
  std::uint64_t malformed_lines_ = 0;
  std::string first_error_;
};

}  // namespace echosight::can
