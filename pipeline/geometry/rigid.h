#pragma once
// Rigid transforms with the AToB naming: a_to_b * p_a = p_b. Message structs carry plain arrays
// (trivially copyable); these helpers convert at the stage boundary.
#include <Eigen/Geometry>

namespace echosight {

inline Eigen::Isometry3d isometry_from(const double position_m[3], const double xyzw[4]) {
  Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
  t.linear() =
      Eigen::Quaterniond(xyzw[3], xyzw[0], xyzw[1], xyzw[2]).normalized().toRotationMatrix();
  t.translation() = Eigen::Vector3d(position_m[0], position_m[1], position_m[2]);
  return t;
}

inline void to_arrays(const Eigen::Isometry3d& t, double position_m[3], double xyzw[4]) {
  const Eigen::Quaterniond q(t.linear());
  position_m[0] = t.translation().x();
  position_m[1] = t.translation().y();
  position_m[2] = t.translation().z();
  xyzw[0] = q.x();
  xyzw[1] = q.y();
  xyzw[2] = q.z();
  xyzw[3] = q.w();
}

}  // namespace echosight
