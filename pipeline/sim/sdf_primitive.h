#pragma once
// SdfPrimitive: a convex solid with an exact signed distance function (negative inside), the
// building block of the simulator's target objects. Kinds (formulas after I. Quilez,
// "distance functions", iquilezles.org):
//   capsule     segment a-b swept by radius ra
//   round cone  convex hull of sphere (a, ra) and sphere (b, rb); needs |ra - rb| < |b - a|
//   round box   box of inner half extents `half` around centre a (orientation to_local), its
//               edges rounded by ra (outer half extents half + ra)
// All three are exact everywhere (inside too), so a union's distance is exact outside it.
//
// Contract: plain data, immutable after construction; every function is const, noexcept,
// allocation-free and safe to call from any thread.
#include <Eigen/Core>
#include <cstdint>

namespace echosight {

struct SdfPrimitive {
  enum class Kind : std::uint8_t { kCapsule, kRoundCone, kRoundBox };
  Kind kind = Kind::kCapsule;
  std::uint8_t label = 0;                       // part label of the points on its surface
  Eigen::Vector3d a = Eigen::Vector3d::Zero();  // segment start, or box centre
  Eigen::Vector3d b = Eigen::Vector3d::Zero();  // segment end (capsule, round cone)
  double ra = 0, rb = 0;                        // radii; round box: edge rounding in ra
  Eigen::Matrix3d to_local = Eigen::Matrix3d::Identity();  // round box: base -> box axes
  Eigen::Vector3d half = Eigen::Vector3d::Zero();          // round box: inner half extents
  Eigen::Vector3d bound_centre = Eigen::Vector3d::Zero();  // bounding sphere
  double bound_radius = 0;

  static SdfPrimitive capsule(const Eigen::Vector3d& a, const Eigen::Vector3d& b, double r,
                              std::uint8_t label);
  static SdfPrimitive round_cone(const Eigen::Vector3d& a, double ra, const Eigen::Vector3d& b,
                                 double rb, std::uint8_t label);
  // box_to_base: columns are the box axes in the base frame (orthonormal).
  static SdfPrimitive round_box(const Eigen::Vector3d& centre, const Eigen::Matrix3d& box_to_base,
                                const Eigen::Vector3d& outer_half, double rounding,
                                std::uint8_t label);

  double sdf(const Eigen::Vector3d& p) const noexcept;
  // Unit outward gradient of sdf (central differences, step 1e-7 m).
  Eigen::Vector3d gradient(const Eigen::Vector3d& p) const noexcept;
  // First t in [t_min, t_max] where the ray o + t d (d unit) enters the solid, to |sdf| < 1e-8 m.
  // Newton's method on the convex f(t) = sdf(o + t d) with a backward-difference slope: every
  // step stays at or before the first root, so no surface is skipped. false: no entry.
  bool intersect(const Eigen::Vector3d& o, const Eigen::Vector3d& d, double t_min, double t_max,
                 double* t_hit) const noexcept;
  // Axis-aligned box holding the solid.
  void bounds(Eigen::Vector3d* lo, Eigen::Vector3d* hi) const noexcept;
};

// Entry and exit of a ray (d unit) through a sphere; false when it misses.
bool ray_sphere(const Eigen::Vector3d& o, const Eigen::Vector3d& d, const Eigen::Vector3d& c,
                double r, double* t0, double* t1) noexcept;

}  // namespace echosight
