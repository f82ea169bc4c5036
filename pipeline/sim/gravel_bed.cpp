#include "pipeline/sim/gravel_bed.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "pipeline/sim/sim_random.h"

namespace echosight {

namespace {
// Quintic fade (Perlin 2002): C2, slope at most 1.875.
inline double fade(double u) { return u * u * u * (u * (u * 6.0 - 15.0) + 10.0); }
inline double dfade(double u) { return 30.0 * u * u * (u - 1.0) * (u - 1.0); }
}  // namespace

GravelBed::GravelBed(const SimSceneConfig& cfg, std::uint64_t seed) : mean_(cfg.bed_thickness_m) {
  const double sizes[3] = {cfg.bed_undulation_size_m, cfg.bed_stone_size_m, cfg.bed_grit_size_m};
  const double amps[3] = {cfg.bed_undulation_amp_m, cfg.bed_stone_amp_m, cfg.bed_grit_amp_m};
  double amp_sum = 0;
  for (int k = 0; k < 3; ++k) {
    if (!(sizes[k] > 0)) throw std::invalid_argument("sim.scene: bed cell size must be > 0");
    Octave& o = oct_[k];
    o.cell = sizes[k];
    o.amp = amps[k];
    // The lattice covers the tank plus one cell each side, so queries slightly outside (the
    // walls' feet, rays leaving the tank) stay defined.
    o.nx = static_cast<int>(std::ceil(cfg.tank_length_m / o.cell)) + 3;
    o.ny = static_cast<int>(std::ceil(cfg.tank_width_m / o.cell)) + 3;
    o.lattice.resize(static_cast<std::size_t>(o.nx + 1) * static_cast<std::size_t>(o.ny + 1));
    double dmax_x = 0, dmax_y = 0;
    for (int j = 0; j <= o.ny; ++j)
      for (int i = 0; i <= o.nx; ++i)
        o.lattice[static_cast<std::size_t>(j) * (o.nx + 1) + i] =
            static_cast<float>(sim_random::symmetric(
                sim_random::hash(seed, sim_random::kBedLattice, static_cast<std::uint64_t>(k),
                                 static_cast<std::uint64_t>(j) * 65536u + i)));
    for (int j = 0; j <= o.ny; ++j)
      for (int i = 0; i <= o.nx; ++i) {
        const float c = o.lattice[static_cast<std::size_t>(j) * (o.nx + 1) + i];
        if (i < o.nx)
          dmax_x = std::max(dmax_x,
                            std::fabs(static_cast<double>(
                                o.lattice[static_cast<std::size_t>(j) * (o.nx + 1) + i + 1] - c)));
        if (j < o.ny)
          dmax_y = std::max(dmax_y,
                            std::fabs(static_cast<double>(
                                o.lattice[static_cast<std::size_t>(j + 1) * (o.nx + 1) + i] - c)));
      }
    // d/dx of bilinear-with-fade value noise: fade'(u) / cell * (a lerp of two lattice
    // differences along x), so |d/dx| <= 1.875 / cell * max |difference|.
    const double gx = o.amp * 1.875 / o.cell * dmax_x;
    const double gy = o.amp * 1.875 / o.cell * dmax_y;
    slope_bound_ += std::hypot(gx, gy);
    slope_x_ += gx;
    slope_y_ += gy;
    amp_sum += o.amp;
  }
  z_min_ = mean_ - amp_sum;
  z_max_ = mean_ + amp_sum;
}

inline void GravelBed::add_octave(const Octave& o, double x, double y, double* h, double* hx,
                                  double* hy) noexcept {
  // Lattice origin one cell before the tank corner.
  const double fx = x / o.cell + 1.0, fy = y / o.cell + 1.0;
  double ix = std::floor(fx), iy = std::floor(fy);
  ix = std::clamp(ix, 0.0, static_cast<double>(o.nx - 1));
  iy = std::clamp(iy, 0.0, static_cast<double>(o.ny - 1));
  const double u = std::clamp(fx - ix, 0.0, 1.0), v = std::clamp(fy - iy, 0.0, 1.0);
  const std::size_t row = static_cast<std::size_t>(o.nx + 1);
  const std::size_t i0 = static_cast<std::size_t>(iy) * row + static_cast<std::size_t>(ix);
  const double c00 = o.lattice[i0], c10 = o.lattice[i0 + 1];
  const double c01 = o.lattice[i0 + row], c11 = o.lattice[i0 + row + 1];
  const double su = fade(u), sv = fade(v);
  const double a = c00 + su * (c10 - c00);
  const double b = c01 + su * (c11 - c01);
  *h += o.amp * (a + sv * (b - a));
  if (hx) {
    const double du = dfade(u) / o.cell, dv = dfade(v) / o.cell;
    *hx += o.amp * du * ((c10 - c00) + sv * ((c11 - c01) - (c10 - c00)));
    *hy += o.amp * dv * (b - a);
  }
}

double GravelBed::height(double x, double y) const noexcept {
  double h = mean_;
  for (const Octave& o : oct_) add_octave(o, x, y, &h, nullptr, nullptr);
  return h;
}

double GravelBed::height(double x, double y, double* dhdx, double* dhdy) const noexcept {
  double h = mean_, hx = 0, hy = 0;
  for (const Octave& o : oct_) add_octave(o, x, y, &h, &hx, &hy);
  *dhdx = hx;
  *dhdy = hy;
  return h;
}

double GravelBed::signed_distance(const Eigen::Vector3d& p) const noexcept {
  double hx, hy;
  const double h = height(p.x(), p.y(), &hx, &hy);
  return (p.z() - h) / std::sqrt(1.0 + hx * hx + hy * hy);
}

Eigen::Vector3d GravelBed::normal(double x, double y) const noexcept {
  double hx, hy;
  height(x, y, &hx, &hy);
  return Eigen::Vector3d(-hx, -hy, 1.0).normalized();
}

bool GravelBed::intersect(const Eigen::Vector3d& o, const Eigen::Vector3d& d, double t_min,
                          double t_max, double* t_hit) const noexcept {
  // Only the slab z_min <= z <= z_max can hold the surface.
  double t0 = t_min, t1 = t_max;
  if (d.z() < 0) {
    t0 = std::max(t0, (z_max_ - o.z()) / d.z());
    t1 = std::min(t1, (z_min_ - o.z()) / d.z());
  } else if (d.z() > 0) {
    t1 = std::min(t1, (z_max_ - o.z()) / d.z());
  } else if (o.z() > z_max_) {
    return false;
  }
  if (t0 > t1) return false;
  // f(t) = z(t) - h(x(t), y(t)) changes at most by |dz| + Lx |dx| + Ly |dy| per metre along
  // the ray: stepping by f / that never passes a zero.
  const double lip = std::fabs(d.z()) + slope_x_ * std::fabs(d.x()) + slope_y_ * std::fabs(d.y());
  double t = t0;
  double f = 0;
  for (int i = 0;; ++i) {
    const Eigen::Vector3d p = o + t * d;
    f = p.z() - height(p.x(), p.y());
    if (f < 1e-4) break;
    t += f / lip;
    if (t > t1 || i > 4000) return false;
  }
  // Bracketed Newton on f(t): lo keeps f > 0, hi (once found) f <= 0.
  double lo = t, hi = -1;
  for (int i = 0; i < 40; ++i) {
    const Eigen::Vector3d p = o + t * d;
    double hx, hy;
    f = p.z() - height(p.x(), p.y(), &hx, &hy);
    if (std::fabs(f) < 1e-8) break;
    if (f > 0)
      lo = t;
    else
      hi = t;
    const double slope = d.z() - hx * d.x() - hy * d.y();
    double next = slope < 0 ? t - f / slope : -1;
    const double cap = hi >= 0 ? hi : lo + 5e-4;
    if (!(next > lo && next < cap)) next = hi >= 0 ? 0.5 * (lo + hi) : lo + f / lip;
    if (hi >= 0 && hi - lo < 1e-10) break;
    t = next;
    if (hi < 0 && t > t1 + 1e-6) return false;
  }
  // No bracket and not converged (a ray grazing a bump): finish with the safe march.
  for (int i = 0; hi < 0 && f > 1e-7 && i < 4000; ++i) {
    t += f / lip;
    if (t > t1) return false;
    const Eigen::Vector3d p = o + t * d;
    f = p.z() - height(p.x(), p.y());
  }
  if (t > t1 + 1e-6) return false;
  *t_hit = t;
  return true;
}

}  // namespace echosight
