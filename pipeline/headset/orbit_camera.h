#pragma once
// OrbitCamera: the interactive window's view, a camera on a sphere about a target point (the
// usual 3D viewer controls). Orbit turns it about the base frame's z axis (yaw, the tank's up)
// and about its own x axis (pitch), always looking at the target; zoom changes the distance;
// pan moves the target in the image plane. It starts from any camera pose (the --out view:
// the viewer's pose or the overhead one), orbiting about the point `distance` ahead of it, and
// reset() returns there. Pure arithmetic, no toolkit: the window (headset_main.cpp) feeds it
// pixel deltas through ViewControls, and the tests drive it directly.
#include <Eigen/Geometry>

namespace echosight::headset {

class OrbitCamera {
 public:
  static constexpr double kRadPerPixel = 0.01;  // orbit: 628 px turn it once round
  static constexpr double kMinDistance = 0.005, kMaxDistance = 100.0;  // metres

  OrbitCamera() { set_home(Eigen::Isometry3d::Identity(), 1.0); }
  // The pose to start from and come back to on reset(); distance (> 0) to the target ahead.
  void set_home(const Eigen::Isometry3d& camera_to_base, double distance);
  void reset();
  // A drag of (dx, dy) pixels: the scene turns with the pointer.
  void orbit(double dx_px, double dy_px);
  // distance x factor (> 1: away), clamped to [kMinDistance, kMaxDistance].
  void zoom(double factor);
  // A drag of (dx, dy) pixels: the point under the pointer at the target's depth follows it
  // (focal_px: the view's focal length in pixels).
  void pan(double dx_px, double dy_px, double focal_px);

  Eigen::Isometry3d camera_to_base() const;
  const Eigen::Vector3d& target() const { return target_; }
  double distance() const { return distance_; }

 private:
  Eigen::Quaterniond rot_;  // camera_to_base rotation (optical convention)
  Eigen::Vector3d target_;
  double distance_ = 1.0;
  Eigen::Quaterniond home_rot_;
  Eigen::Vector3d home_target_;
  double home_distance_ = 1.0;
};

}  // namespace echosight::headset
