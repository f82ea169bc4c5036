#pragma once
// McapFrameSource / McapPoseSource: replay of a session recorded by `echosightd --record`
// (frames.source = "mcap", poses.source = "mcap"; docs/file-formats.md, "Session recordings").
// Frames come from /echosight/frames (sensor_msgs/Image mono8), poses from
// /echosight/probe_pose (geometry_msgs/PoseStamped), each message's log time being the capture
// (frames) or sample (poses) time of the live run. Each source reads the file front to back
// with its own reader (mcap_reader.h), so both play from one file on their own threads.
// Replayed with the recorded config, the run's cloud is reproduced bit for bit: the frames'
// bytes, their times and the accepted poses are those the live pipeline was given.
//
// A truncated, corrupt or foreign file is read up to the damage: what came before plays, the
// source then ends, and end_reason() names the byte offset and the reason. A file without the
// channel is refused at open.
#include <memory>
#include <string>

#include "pipeline/mcap/mcap_reader.h"
#include "pipeline/sources/frame_source.h"
#include "pipeline/sources/pose_source.h"

namespace echosight {

inline constexpr const char* kMcapFramesTopic = "/echosight/frames";
inline constexpr const char* kMcapPosesTopic = "/echosight/probe_pose";

class McapFrameSource final : public FrameSource {
 public:
  // Throws std::runtime_error naming the file when it is not MCAP or has no frames channel,
  // or when its frames are not width x height mono8.
  McapFrameSource(const std::string& path, int width, int height);
  const char* name() const override { return "mcap"; }
  int width() const override { return width_; }
  int height() const override { return height_; }
  std::optional<TimeNs> first_timestamp_ns() const override { return first_t_; }
  std::vector<std::pair<std::string, std::uint64_t>> source_counters() const override;
  std::string end_reason() const override;
  ReadResult read(std::uint8_t* dst, FrameInfo* info) noexcept override;

 private:
  std::string path_;
  std::unique_ptr<mcap::McapReader> reader_;
  int width_, height_;
  std::uint16_t channel_ = 0;
  std::optional<TimeNs> first_t_;
  std::uint64_t frames_ = 0, malformed_ = 0;
};

class McapPoseSource final : public PoseSource {
 public:
  explicit McapPoseSource(const std::string& path);
  const char* name() const override { return "mcap"; }
  std::optional<TimeNs> first_timestamp_ns() const override { return first_t_; }
  std::vector<std::pair<std::string, std::uint64_t>> source_counters() const override;
  std::string end_reason() const override;
  ReadResult read(PoseSample* out, PoseReject* why, std::uint64_t* where) noexcept override;

 private:
  std::string path_;
  std::unique_ptr<mcap::McapReader> reader_;
  std::uint16_t channel_ = 0;
  std::optional<TimeNs> first_t_;
  std::uint64_t poses_ = 0, malformed_ = 0, index_ = 0;
};

}  // namespace echosight
