#pragma once
// Simulation: one simulated scan, built once at start-up from a SimConfig: the scene, the rig
// (fan geometry and the calibration chain) and the trajectory, plus the frame and pose clocks.
// Shared (std::shared_ptr<const Simulation>) by SimFrameSource and SimPoseSource, which read it
// from the grabber and pose reader threads; nothing in it changes after create(), so reading it
// from any number of threads is safe.
//
// Clocks (scan time, before the daemon's time shift): frame k shows the scene at
// frame_time_ns(k) = round(k * 1e9 / fps); pose k is the robot at pose_time_ns(k) =
// round(k * 1e9 / pose_rate_hz), from t = 0 to pose_tail_s past the last frame's stamp (its
// scene time plus a positive video_delay_s).
#include <Eigen/Geometry>
#include <cstdint>
#include <memory>
#include <vector>

#include "pipeline/geometry/fan_geometry.h"
#include "pipeline/runtime/clock.h"
#include "pipeline/sim/scene.h"
#include "pipeline/sim/sim_config.h"
#include "pipeline/sim/trajectory.h"

namespace echosight {

// The probe as mounted: where the image lies in the probe, where the probe sits on the flange.
struct Rig {
  FanGeometry fan;
  Eigen::Affine3d image_to_probe = Eigen::Affine3d::Identity();       // pixels -> probe, metres
  Eigen::Isometry3d probe_to_flange = Eigen::Isometry3d::Identity();  // hand-eye
};

class Simulation {
 public:
  // Validates the config (std::invalid_argument naming the field) and builds everything.
  static std::shared_ptr<const Simulation> create(const SimConfig& cfg);

  const SimConfig& config() const { return cfg_; }
  const Scene& scene() const { return scene_; }
  const Trajectory& trajectory() const { return trajectory_; }
  const Rig& rig() const { return rig_; }

  double duration_s() const { return trajectory_.duration_s(); }
  std::uint64_t frame_count() const { return frame_count_; }
  TimeNs frame_time_ns(std::uint64_t k) const noexcept;
  std::uint64_t pose_count() const { return pose_count_; }
  TimeNs pose_time_ns(std::uint64_t k) const noexcept;
  // Frames the capture loses (SimFrameDropConfig): SimFrameSource skips them; frame_count()
  // still counts them (the scanner made them), frames_dropped() says how many.
  bool frame_dropped(std::uint64_t k) const noexcept {
    return k < dropped_.size() && dropped_[k] != 0;
  }
  std::uint64_t frames_dropped() const { return frames_dropped_; }
  // Screen-grab faults (SimGrabConfig), drawn per frame from the seed; frame 0 is never
  // faulty (it has no predecessor). frame_tear_row(k): the first grabbed row that still comes
  // from frame k - 1, 0 when frame k is not torn.
  bool frame_duplicated(std::uint64_t k) const noexcept {
    return k < grab_fault_.size() && grab_fault_[k] == kDuplicated;
  }
  int frame_tear_row(std::uint64_t k) const noexcept {
    return k < grab_fault_.size() && grab_fault_[k] == kTorn ? tear_row_[k] : 0;
  }
  std::uint64_t frames_duplicated() const { return frames_duplicated_; }
  std::uint64_t frames_torn() const { return frames_torn_; }

  Simulation(const SimConfig& cfg, int);  // use create()

 private:
  SimConfig cfg_;
  Rig rig_;
  Scene scene_;
  Trajectory trajectory_;
  std::uint64_t frame_count_ = 0, pose_count_ = 0;
  std::vector<std::uint8_t> dropped_;  // per frame, 1 = lost by the capture
  std::uint64_t frames_dropped_ = 0;
  static constexpr std::uint8_t kDuplicated = 1, kTorn = 2;
  std::vector<std::uint8_t> grab_fault_;  // per frame: 0, kDuplicated or kTorn
  std::vector<std::uint16_t> tear_row_;   // per frame (torn ones)
  std::uint64_t frames_duplicated_ = 0, frames_torn_ = 0;
};

}  // namespace echosight
