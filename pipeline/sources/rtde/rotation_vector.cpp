#include "pipeline/sources/rtde/rotation_vector.h"

#include <cmath>

namespace echosight {

void rotation_vector_to_quaternion(const double rv[3], double xyzw[4]) noexcept {
  const double angle = std::sqrt(rv[0] * rv[0] + rv[1] * rv[1] + rv[2] * rv[2]);
  const double h = 0.5 * angle;
  // sin(h) / angle, by series near zero where the division loses precision.
  const double s = angle < 1e-4 ? 0.5 - angle * angle / 48.0 : std::sin(h) / angle;
  xyzw[0] = rv[0] * s;
  xyzw[1] = rv[1] * s;
  xyzw[2] = rv[2] * s;
  xyzw[3] = std::cos(h);
}

void quaternion_to_rotation_vector(const double q_in[4], double rv[3]) noexcept {
  double q[4] = {q_in[0], q_in[1], q_in[2], q_in[3]};
  if (q[3] < 0)
    for (double& v : q) v = -v;
  const double sn = std::sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2]);
  const double angle = 2.0 * std::atan2(sn, q[3]);
  // angle / sin(angle / 2), by series near zero.
  const double k = sn < 1e-8 ? 2.0 / q[3] : angle / sn;
  for (int i = 0; i < 3; ++i) rv[i] = q[i] * k;
}

}  // namespace echosight
