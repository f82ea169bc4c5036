#include "pipeline/headset/orbit_camera.h"

#include <algorithm>
#include <cmath>

namespace echosight::headset {

void OrbitCamera::set_home(const Eigen::Isometry3d& camera_to_base, double distance) {
  if (!(distance > 0) || !std::isfinite(distance)) distance = 1.0;
  home_distance_ = std::clamp(distance, kMinDistance, kMaxDistance);
  home_rot_ = Eigen::Quaterniond(camera_to_base.linear()).normalized();
  home_target_ =
      camera_to_base.translation() + home_distance_ * (home_rot_ * Eigen::Vector3d::UnitZ());
  reset();
}

void OrbitCamera::reset() {
  rot_ = home_rot_;
  target_ = home_target_;
  distance_ = home_distance_;
}

void OrbitCamera::orbit(double dx_px, double dy_px) {
  // As if the pointer held the scene's near side: dragging right moves the camera left round
  // the target (yaw about base z), dragging down moves it up over the target (pitch about its
  // own x), so the scene turns with the pointer.
  const Eigen::AngleAxisd yaw(-dx_px * kRadPerPixel, Eigen::Vector3d::UnitZ());
  const Eigen::AngleAxisd pitch(-dy_px * kRadPerPixel, Eigen::Vector3d::UnitX());
  rot_ = (yaw * rot_ * pitch).normalized();  // renormalised: no drift over a long session
}

void OrbitCamera::zoom(double factor) {
  if (!(factor > 0) || !std::isfinite(factor)) return;
  distance_ = std::clamp(distance_ * factor, kMinDistance, kMaxDistance);
}

void OrbitCamera::pan(double dx_px, double dy_px, double focal_px) {
  if (!(focal_px > 0)) return;
  // At the target's depth one pixel is distance / focal metres; the target moves against the
  // drag so the scene moves with it.
  const double m = distance_ / focal_px;
  target_ -= rot_ * Eigen::Vector3d(dx_px * m, dy_px * m, 0);
}

Eigen::Isometry3d OrbitCamera::camera_to_base() const {
  Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
  t.linear() = rot_.toRotationMatrix();
  t.translation() = target_ - distance_ * (rot_ * Eigen::Vector3d::UnitZ());
  return t;
}

}  // namespace echosight::headset
