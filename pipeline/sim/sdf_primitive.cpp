#include "pipeline/sim/sdf_primitive.h"

#include <algorithm>
#include <cmath>

namespace echosight {

SdfPrimitive SdfPrimitive::capsule(const Eigen::Vector3d& a, const Eigen::Vector3d& b, double r,
                                   std::uint8_t label) {
  SdfPrimitive s;
  s.kind = Kind::kCapsule;
  s.label = label;
  s.a = a;
  s.b = b;
  s.ra = r;
  s.bound_centre = 0.5 * (a + b);
  s.bound_radius = 0.5 * (b - a).norm() + r;
  return s;
}

SdfPrimitive SdfPrimitive::round_cone(const Eigen::Vector3d& a, double ra, const Eigen::Vector3d& b,
                                      double rb, std::uint8_t label) {
  SdfPrimitive s;
  s.kind = Kind::kRoundCone;
  s.label = label;
  s.a = a;
  s.b = b;
  s.ra = ra;
  s.rb = rb;
  s.bound_centre = 0.5 * (a + b);
  s.bound_radius = 0.5 * (b - a).norm() + std::max(ra, rb);
  return s;
}

SdfPrimitive SdfPrimitive::round_box(const Eigen::Vector3d& centre,
                                     const Eigen::Matrix3d& box_to_base,
                                     const Eigen::Vector3d& outer_half, double rounding,
                                     std::uint8_t label) {
  SdfPrimitive s;
  s.kind = Kind::kRoundBox;
  s.label = label;
  s.a = centre;
  s.to_local = box_to_base.transpose();
  s.ra = rounding;
  s.half = (outer_half.array() - rounding).max(0.0).matrix();
  s.bound_centre = centre;
  s.bound_radius = s.half.norm() + rounding;
  return s;
}

double SdfPrimitive::sdf(const Eigen::Vector3d& p) const noexcept {
  switch (kind) {
    case Kind::kCapsule: {
      const Eigen::Vector3d pa = p - a, ba = b - a;
      const double h = std::clamp(pa.dot(ba) / ba.squaredNorm(), 0.0, 1.0);
      return (pa - h * ba).norm() - ra;
    }
    case Kind::kRoundCone: {
      // Quilez's exact round cone, one square root.
      const Eigen::Vector3d ba = b - a, pa = p - a;
      const double l2 = ba.squaredNorm();
      const double rr = ra - rb;
      const double a2 = l2 - rr * rr;
      const double il2 = 1.0 / l2;
      const double y = pa.dot(ba);
      const double z = y - l2;
      const double x2 = (pa * l2 - ba * y).squaredNorm();
      const double y2 = y * y * l2;
      const double z2 = z * z * l2;
      const double k = (rr > 0 ? 1.0 : (rr < 0 ? -1.0 : 0.0)) * rr * rr * x2;
      const double sz = z > 0 ? 1.0 : (z < 0 ? -1.0 : 0.0);
      const double sy = y > 0 ? 1.0 : (y < 0 ? -1.0 : 0.0);
      if (sz * a2 * z2 > k) return std::sqrt(x2 + z2) * il2 - rb;
      if (sy * a2 * y2 < k) return std::sqrt(x2 + y2) * il2 - ra;
      return (std::sqrt(x2 * a2 * il2) + y * rr) * il2 - ra;
    }
    case Kind::kRoundBox: {
      const Eigen::Vector3d q = (to_local * (p - a)).cwiseAbs() - half;
      const double outside = q.cwiseMax(0.0).norm();
      const double inside = std::min(q.maxCoeff(), 0.0);
      return outside + inside - ra;
    }
  }
  return 0.0;
}

Eigen::Vector3d SdfPrimitive::gradient(const Eigen::Vector3d& p) const noexcept {
  constexpr double h = 1e-7;
  Eigen::Vector3d g;
  for (int i = 0; i < 3; ++i) {
    Eigen::Vector3d e = Eigen::Vector3d::Zero();
    e[i] = h;
    g[i] = sdf(p + e) - sdf(p - e);
  }
  const double n = g.norm();
  return n > 0 ? Eigen::Vector3d(g / n) : Eigen::Vector3d::UnitZ();
}

bool ray_sphere(const Eigen::Vector3d& o, const Eigen::Vector3d& d, const Eigen::Vector3d& c,
                double r, double* t0, double* t1) noexcept {
  const Eigen::Vector3d oc = o - c;
  const double b = oc.dot(d);
  const double disc = b * b - (oc.squaredNorm() - r * r);
  if (disc < 0) return false;
  const double s = std::sqrt(disc);
  *t0 = -b - s;
  *t1 = -b + s;
  return true;
}

bool SdfPrimitive::intersect(const Eigen::Vector3d& o, const Eigen::Vector3d& d, double t_min,
                             double t_max, double* t_hit) const noexcept {
  double s0, s1;
  if (!ray_sphere(o, d, bound_centre, bound_radius, &s0, &s1)) return false;
  double t = std::max(t_min, s0);
  const double t_end = std::min(t_max, s1);
  if (t > t_end) return false;
  constexpr double kTol = 1e-8;   // metres: far below the 1e-5 m the docs promise
  constexpr double kStep = 1e-6;  // backward-difference step
  for (int i = 0; i < 64; ++i) {
    const double f = sdf(o + t * d);
    if (f < kTol) {
      *t_hit = t;
      return t <= t_end;
    }
    // Convex f: the slope over [t - h, t] is <= f'(t), so f / |slope| <= the Newton step,
    // which itself never passes the first root.
    const double slope = (f - sdf(o + (t - kStep) * d)) / kStep;
    if (slope >= 0) return false;  // moving away from the solid: no entry ahead
    t += f / -slope;
    if (t > t_end) return false;
  }
  // Grazing rays converge linearly; 64 steps that did not reach kTol are a tangent miss.
  return false;
}

void SdfPrimitive::bounds(Eigen::Vector3d* lo, Eigen::Vector3d* hi) const noexcept {
  switch (kind) {
    case Kind::kCapsule:
      *lo = a.cwiseMin(b).array() - ra;
      *hi = a.cwiseMax(b).array() + ra;
      return;
    case Kind::kRoundCone:
      *lo = (a.array() - ra).min(b.array() - rb).matrix();
      *hi = (a.array() + ra).max(b.array() + rb).matrix();
      return;
    case Kind::kRoundBox: {
      // |R| * (half + r): the box's extent along each base axis.
      const Eigen::Vector3d e = to_local.transpose().cwiseAbs() * (half.array() + ra).matrix();
      *lo = a - e;
      *hi = a + e;
      return;
    }
  }
}

}  // namespace echosight
