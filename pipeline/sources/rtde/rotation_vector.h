#pragma once
// Rotation vector (axis * angle, radians: UR's rx, ry, rz of actual_TCP_pose) <-> unit
// quaternion (x, y, z, w), through Rodrigues' formula.
//
// Contract: noexcept, allocation-free; exact to rounding for every angle including 0 (a Taylor
// series below 1e-4 rad keeps small angles accurate) and pi. quaternion_to_rotation_vector
// returns the vector of angle in [0, pi] (q and -q are the same rotation).
namespace echosight {

void rotation_vector_to_quaternion(const double rv[3], double xyzw[4]) noexcept;
void quaternion_to_rotation_vector(const double xyzw[4], double rv[3]) noexcept;

}  // namespace echosight
