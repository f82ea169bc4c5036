#pragma once
// The simulator as the daemon's frame and pose sources. Both share one immutable Simulation
// (built once at start-up), so their clocks agree: frame k shows the scene at
// Simulation::frame_time_ns(k), pose k is the robot at Simulation::pose_time_ns(k).
//
// SimFrameSource: grabs frame k on read() (ScreenGrab: the FanRenderer's display, resampled,
//   with analog noise, torn and duplicated frames; no allocation, no sleeping: the grabber
//   paces replay sources). t_capture_ns = shift + frame_time_ns(k) + video_delay_s.
//   frame_count() is known, is_live() is false, kEnd after the last frame. Frames the
//   capture loses (Simulation::frame_dropped) are skipped: source_index jumps over them.
//   Capture latency: frame k shows the scene at frame_time_ns(k) and is stamped
//   video_delay_s later, as a grabber stamps a frame on arrival.
// SimPoseSource: FlangeToBase at pose_rate_hz from t = 0 to pose_tail_s past the last frame.
//   With noise on: per-axis position noise, small-angle rotation noise and a time-stamp jitter
//   (the pose is the robot's at the nominal instant; the stamp is off by the jitter, clipped at
//   3 sigma; pose 0 is stamped exactly 0), all drawn from a counter-based hash of (seed, k).
//   seq = k; t_published_ns = t_sample_ns (the pose reader stage stamps the real push time).
// Both report first_timestamp_ns() = 0. read() is noexcept, allocation-free, and is called by
// one thread per source.
#include <cstdint>
#include <memory>
#include <optional>

#include "pipeline/sim/screen_grab.h"
#include "pipeline/sim/simulation.h"
#include "pipeline/sources/frame_source.h"
#include "pipeline/sources/pose_source.h"

namespace echosight {

class SimFrameSource : public FrameSource {
 public:
  explicit SimFrameSource(std::shared_ptr<const Simulation> sim);
  const char* name() const override { return "sim"; }
  int width() const override { return grab_.width(); }
  int height() const override { return grab_.height(); }
  bool is_live() const override { return false; }
  std::optional<TimeNs> first_timestamp_ns() const override { return TimeNs{0}; }
  std::optional<std::uint64_t> frame_count() const override { return sim_->frame_count(); }
  ReadResult read(std::uint8_t* dst, FrameInfo* info) noexcept override;
  // Passes over the frames read() would stamp before t_capture_ns, without rendering them;
  // returns how many. For a writer paced in real time that has fallen behind (a scanner's
  // video output never does: it drops frames), so it renders only frames it can still send.
  // Same thread as read().
  std::uint64_t skip_before(TimeNs t_capture_ns) noexcept;

 private:
  std::shared_ptr<const Simulation> sim_;
  ScreenGrab grab_;
  TimeNs video_delay_ns_ = 0;
  std::uint64_t next_ = 0;
};

class SimPoseSource : public PoseSource {
 public:
  explicit SimPoseSource(std::shared_ptr<const Simulation> sim);
  const char* name() const override { return "sim"; }
  bool is_live() const override { return false; }
  std::optional<TimeNs> first_timestamp_ns() const override { return TimeNs{0}; }
  ReadResult read(PoseSample* out, PoseReject* why, std::uint64_t* where) noexcept override;

  // Pose k as this source reports it (noise included), shift not applied. For tests and tools.
  void sample(std::uint64_t k, PoseSample* out) const noexcept;

 private:
  std::shared_ptr<const Simulation> sim_;
  std::uint64_t next_ = 0;
};

}  // namespace echosight
