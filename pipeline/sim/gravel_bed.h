#pragma once
// GravelBed: the tank's gravel as a height field z = h(x, y) over the tank floor, the sum of
// three octaves of seeded value noise (quintic-faded lattice noise, so h is C2 and its gradient
// is analytic) around the mean bed thickness. The solid is everything below h.
//
// Distance to the bed surface is approximated by |z - h| / sqrt(1 + |grad h|^2) (the distance to
// the tangent plane under p): exact on the surface, first order in the offset. Its error is
// below curvature * offset^2 / 2; with the default bumps (radius of curvature >= ~8 mm) that is
// under 1 % of the offset within 1 mm of the surface (docs/simulator.md, measured in
// tests/unit/sim_scene_test.cpp).
//
// Contract: built once (allocates the lattices, may throw std::invalid_argument), then
// immutable; every query is const, noexcept, allocation-free and thread-safe.
#include <Eigen/Core>
#include <cstdint>
#include <vector>

#include "pipeline/sim/sim_config.h"

namespace echosight {

class GravelBed {
 public:
  GravelBed(const SimSceneConfig& cfg, std::uint64_t seed);

  double height(double x, double y) const noexcept;
  double height(double x, double y, double* dhdx, double* dhdy) const noexcept;
  // Signed distance estimate to the bed surface (negative below it), see the header comment.
  double signed_distance(const Eigen::Vector3d& p) const noexcept;
  Eigen::Vector3d normal(double x, double y) const noexcept;  // unit, upward

  // First t in [t_min, t_max] where o + t d (d unit) goes below h, to |z - h| < 1e-8 m:
  // Lipschitz-bounded marching (never skips a crossing) until the vertical gap is under
  // 0.1 mm, then bracketed Newton steps of at most 0.5 mm (a crossing can only be missed where
  // the ray grazes a bump by less than 0.1 mm).
  bool intersect(const Eigen::Vector3d& o, const Eigen::Vector3d& d, double t_min, double t_max,
                 double* t_hit) const noexcept;

  double min_height() const { return z_min_; }  // bounds of h over the tank
  double max_height() const { return z_max_; }
  double slope_bound() const { return slope_bound_; }  // >= |grad h| everywhere

 private:
  struct Octave {
    double cell = 1, amp = 0;
    int nx = 0, ny = 0;
    std::vector<float> lattice;  // (nx + 1) x (ny + 1) values in [-1, 1]
  };
  static void add_octave(const Octave& o, double x, double y, double* h, double* hx,
                         double* hy) noexcept;

  double mean_ = 0;
  double z_min_ = 0, z_max_ = 0, slope_bound_ = 0;
  double slope_x_ = 0, slope_y_ = 0;  // >= |dh/dx|, |dh/dy| everywhere
  Octave oct_[3];
};

}  // namespace echosight
