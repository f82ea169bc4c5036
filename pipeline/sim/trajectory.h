#pragma once
// Trajectory: the robot's scan as FlangeToBase(t), after the paper's protocol: a grid of level
// passes (probe looking straight down, image plane across the sweep direction, several passes
// side by side covering the objects), then passes with the probe rolled about the sweep
// direction (the fan tilted within its own plane) at each configured angle, to see the objects'
// sides. Passes run at constant speed with smooth speed-up / slow-down ramps (C2), transitions
// between passes are minimum-jerk moves from rest to rest (position lerp and orientation slerp
// on the same quintic time law), and frames keep being captured during all of it.
// Poses are planned for the probe (its apex) and mapped to the flange through ProbeToFlange.
// Kinds (SimTrajectoryConfig::kind): grid + tilt (above), tilt only (the tilted passes alone),
// freehand: one segment in which each of x, y, height, roll, pitch and yaw is a sum of three
// sines of seeded frequency and phase (smooth, bounded by the configured limits, never leaving
// them), time-scaled so the mean apex speed is freehand_speed_mps; vertical: level over the
// box centre, height h + A cos(2 pi t / T); calibration: over the box centre, the apex swings
// out and back, L sin(2 pi t K / D), along a direction that turns by 180 degrees over the scan
// (yaw sweep_yaw + 180 t / D), the probe rolled in its image plane by A sin(2 pi t / 7.3 s),
// pitched out of it by A sin(2 pi t / 5.1 s + 1) and raised by H sin(2 pi t / 4.3 s + 2)
// (incommensurate periods: no two motions stay in step).
//
// Contract: built once (allocates its segment table, may throw std::invalid_argument), then
// immutable; flange_to_base / probe_to_base are const, noexcept, allocation-free, thread-safe,
// continuous in t, and clamp t to [0, duration_s()].
#include <Eigen/Geometry>
#include <string>
#include <vector>

#include "pipeline/sim/sim_config.h"

namespace echosight {

class Trajectory {
 public:
  // target: the box the passes must cover (Scene::objects_box()).
  Trajectory(const SimTrajectoryConfig& cfg, const Eigen::AlignedBox3d& target,
             const Eigen::Isometry3d& probe_to_flange);

  Eigen::Isometry3d probe_to_base(double t_s) const noexcept;
  Eigen::Isometry3d flange_to_base(double t_s) const noexcept;
  double duration_s() const { return duration_s_; }

  struct Segment {
    enum class Kind { kPass, kTransition };
    Kind kind = Kind::kPass;
    std::string name;  // "grid 1/3", "tilt +25 2/2", "transition" (for logs and docs)
    double t0 = 0, duration = 0;
    Eigen::Vector3d p0 = Eigen::Vector3d::Zero(), p1 = Eigen::Vector3d::Zero();  // apex
    Eigen::Quaterniond q0 = Eigen::Quaterniond::Identity(), q1 = Eigen::Quaterniond::Identity();
    double ramp_s = 0;  // passes: speed-up / slow-down time
  };
  const std::vector<Segment>& segments() const { return segments_; }

 private:
  void add_pass(const std::string& name, const Eigen::Vector3d& a, const Eigen::Vector3d& b,
                const Eigen::Quaterniond& q);
  void add_transition(const Eigen::Vector3d& p1, const Eigen::Quaterniond& q1);
  static double progress(const Segment& s, double tau) noexcept;  // 0..1
  void build_freehand(const Eigen::AlignedBox3d& target);
  Eigen::Isometry3d freehand_probe_to_base(double t_s) const noexcept;
  double wander(int dof, double t_s) const noexcept;  // in [-1, 1]

  // Freehand: per degree of freedom (x, y, z, roll, pitch, yaw) three sines.
  struct Sine {
    double weight = 0, omega = 0, phase = 0;
  };
  bool freehand_ = false;
  bool vertical_ = false;
  bool calibration_ = false;
  Eigen::Isometry3d calibration_probe_to_base(double t_s) const noexcept;
  Sine sines_[6][3];
  double time_scale_ = 1.0;
  Eigen::Vector3d wander_centre_ = Eigen::Vector3d::Zero();
  Eigen::Vector3d wander_half_ = Eigen::Vector3d::Zero();   // x, y, z half ranges
  Eigen::Vector3d wander_angle_ = Eigen::Vector3d::Zero();  // roll, pitch, yaw limits, rad
  Eigen::Quaterniond q_level_ = Eigen::Quaterniond::Identity();

  SimTrajectoryConfig cfg_;
  Eigen::Isometry3d flange_to_probe_;
  std::vector<Segment> segments_;
  std::vector<double> starts_;  // segments_[i].t0, for the binary search
  double duration_s_ = 0;
};

}  // namespace echosight
