#include "pipeline/sim/water_column.h"

#include <algorithm>
#include <cmath>

#include "pipeline/geometry/angles.h"
#include "pipeline/sim/sim_random.h"

namespace echosight {

namespace {

// About this many members per lattice cell: few enough that a cell near the slice costs little,
// enough that the cells' bookkeeping does not dominate.
constexpr double kMembersPerCell = 8.0;

// Fish body semi-axes as shares of its length: length, width, height (a slim fish).
constexpr double kFishHalfLength = 0.5, kFishHalfWidth = 0.075, kFishHalfHeight = 0.11;
constexpr double kFishBobAmplitudeM = 2e-3;  // gentle up and down while swimming
constexpr double kFishBobPeriodS = 3.0;

double lattice_cell(double per_m3) {
  return std::clamp(std::cbrt(kMembersPerCell / per_m3), 2e-3, 0.04);
}

// x^2 / (1 + x^2): the Rayleigh (ka << 1, echo ~ a^3) to geometric (ka >> 1, echo ~ a) change
// of a small sphere's backscatter, as a * this(ka).
double rayleigh_to_geometric(double ka) { return ka * ka / (1.0 + ka * ka); }

}  // namespace

WaterColumn::WaterColumn(const SimWaterConfig& cfg, const SimSceneConfig& scene,
                         const Eigen::AlignedBox3d& objects_box, std::uint64_t seed,
                         double wavelength_m)
    : cfg_(cfg),
      water_box_(Eigen::Vector3d::Zero(),
                 Eigen::Vector3d(scene.tank_length_m, scene.tank_width_m, scene.water_level_m)),
      wavenumber_(2.0 * kPi / wavelength_m),
      particles_(new WaterParticle[kMaxParticles]),
      bodies_(new Body[kMaxBodies]) {
  const Eigen::Vector3d current =
      cfg.current_mps * Eigen::Vector3d(std::cos(cfg.current_heading_deg * kDeg),
                                        std::sin(cfg.current_heading_deg * kDeg), 0.0);
  if (cfg.particles_per_litre > 0) {
    Population& p = particles_pop_;
    p.kind = SurfaceKind::kParticle;
    p.key = sim_random::hash(seed, sim_random::kParticles);
    const double per_m3 = cfg.particles_per_litre * 1e3;
    p.cell_m = lattice_cell(per_m3);
    p.per_cell = per_m3 * p.cell_m * p.cell_m * p.cell_m;
    p.velocity = current;
    p.lifetime_s = cfg.particle_lifetime_s;
    p.drift_sigma_mps = cfg.particle_drift_mps;
    p.diameter_m = cfg.particle_diameter_m;
    p.spread = cfg.particle_size_spread;
    // Drift is clipped at 3 sigma per axis and lasts at most a lifetime.
    p.margin_m = 3.0 * std::sqrt(3.0) * p.drift_sigma_mps * p.lifetime_s +
                 0.5 * p.diameter_m * (1 + p.spread);
  }
  if (cfg.bubbles_per_litre > 0) {
    Population& b = bubbles_pop_;
    b.kind = SurfaceKind::kBubble;
    b.key = sim_random::hash(seed, sim_random::kBubbles);
    const double per_m3 = cfg.bubbles_per_litre * 1e3;
    b.cell_m = lattice_cell(per_m3);
    b.per_cell = per_m3 * b.cell_m * b.cell_m * b.cell_m;
    b.velocity = current + Eigen::Vector3d(0, 0, cfg.bubble_rise_mps);
    b.diameter_m = cfg.bubble_diameter_m;
    b.margin_m = 0.5 * b.diameter_m;
  }
  fish_centre_ = objects_box.center().head<2>();
  fish_key_ = sim_random::hash(seed, sim_random::kFish);
}

WaterColumn::~WaterColumn() = default;

double WaterColumn::size_factor(double d) const noexcept {
  const double d0 = cfg_.particle_diameter_m;
  return (d / d0) * rayleigh_to_geometric(0.5 * wavenumber_ * d) /
         rayleigh_to_geometric(0.5 * wavenumber_ * d0);
}

double WaterColumn::lobe(SurfaceKind kind, double c) noexcept {
  c = std::clamp(c, 0.0, 1.0);
  if (kind == SurfaceKind::kBubble) {
    const double c2 = c * c, c4 = c2 * c2;
    return 0.75 * c4 * c4 + 0.25 * c;
  }
  return 0.25 * c * c + 0.75 * c;
}

template <typename Emit>
void WaterColumn::visit(const Population& pop, double t, const WaterSlice& s, double reach,
                        Emit&& emit) const noexcept {
  using sim_random::hash;
  using sim_random::uniform;
  const double c = pop.cell_m;
  // A member strays at most margin from its cell: a cell matters when its centre lies within
  // this of the slab around the fan.
  const double cell_reach = 0.5 * std::sqrt(3.0) * c + pop.margin_m;
  // The fan's box (its whole disc), within the tank's water, in the lattice's moving frame.
  Eigen::Vector3d half;
  for (int i = 0; i < 3; ++i)
    half[i] = s.range_m * std::sqrt(std::max(0.0, 1.0 - s.normal[i] * s.normal[i])) + reach;
  const Eigen::Vector3d shift = pop.velocity * t;
  const Eigen::Vector3d lo =
      (s.apex - half).cwiseMax(water_box_.min()) - shift - Eigen::Vector3d::Constant(pop.margin_m);
  const Eigen::Vector3d hi =
      (s.apex + half).cwiseMin(water_box_.max()) - shift + Eigen::Vector3d::Constant(pop.margin_m);
  if ((hi.array() < lo.array()).any()) return;
  std::int64_t i0[3], i1[3];
  for (int i = 0; i < 3; ++i) {
    i0[i] = static_cast<std::int64_t>(std::floor(lo[i] / c));
    i1[i] = static_cast<std::int64_t>(std::floor(hi[i] / c));
  }
  const double whole = std::floor(pop.per_cell), frac = pop.per_cell - whole;
  for (std::int64_t ix = i0[0]; ix <= i1[0]; ++ix)
    for (std::int64_t iy = i0[1]; iy <= i1[1]; ++iy)
      for (std::int64_t iz = i0[2]; iz <= i1[2]; ++iz) {
        const Eigen::Vector3d centre =
            Eigen::Vector3d((ix + 0.5) * c, (iy + 0.5) * c, (iz + 0.5) * c) + shift;
        const Eigen::Vector3d rel = centre - s.apex;
        const double e = rel.dot(s.normal);
        if (std::fabs(e) > reach + cell_reach) continue;
        const Eigen::Vector3d inplane = rel - e * s.normal;
        const double rho = inplane.norm();
        if (rho > s.range_m + cell_reach) continue;
        // Outside the fan's sector by more than the cell's reach (angle test, with the cell's
        // angular size about the apex).
        if (rho > cell_reach) {
          const double ca = inplane.dot(s.centre_dir) / rho;
          const double widen = std::asin(std::min(1.0, cell_reach / rho));
          if (ca < std::cos(std::min(kPi, s.half_angle_rad + widen))) continue;
        }
        const std::uint64_t ck = hash(
            hash(hash(pop.key, static_cast<std::uint64_t>(ix)), static_cast<std::uint64_t>(iy)),
            static_cast<std::uint64_t>(iz));
        const int n = static_cast<int>(whole) + (uniform(sim_random::mix64(ck)) < frac ? 1 : 0);
        for (int j = 0; j < n; ++j) {
          const std::uint64_t h0 = hash(ck, static_cast<std::uint64_t>(j));
          double age = t;
          std::uint64_t h1 = h0;
          if (pop.lifetime_s > 0) {
            // Staggered turnover: slot j's g-th member lives [(g - phase) L, (g + 1 - phase) L).
            const double phase = uniform(h0);
            const double g = std::floor(t / pop.lifetime_s + phase);
            age = t - (g - phase) * pop.lifetime_s;
            h1 = hash(h0, static_cast<std::uint64_t>(static_cast<std::int64_t>(g)));
          }
          Eigen::Vector3d p((ix + uniform(hash(h1, 1))) * c, (iy + uniform(hash(h1, 2))) * c,
                            (iz + uniform(hash(h1, 3))) * c);
          if (pop.drift_sigma_mps > 0)
            for (int i = 0; i < 3; ++i)
              p[i] += pop.drift_sigma_mps * age *
                      std::clamp(sim_random::gaussian(hash(h1, 4 + i)), -3.0, 3.0);
          p += shift;
          if (!water_box_.contains(p)) continue;
          const double d = pop.diameter_m * (1.0 + pop.spread * sim_random::symmetric(hash(h1, 7)));
          if (std::fabs((p - s.apex).dot(s.normal)) > reach + 0.5 * d) continue;
          if ((p - s.apex).norm() > s.range_m + 0.5 * d) continue;
          emit(p, d);
        }
      }
}

void WaterColumn::add_body(const Eigen::Vector3d& c, const Eigen::Matrix3d& to_unit,
                           SurfaceKind kind, double reflectivity, double transmission) noexcept {
  if (n_bodies_ >= kMaxBodies) {
    ++overflow_;
    return;
  }
  bodies_[n_bodies_++] = Body{c, to_unit, kind, reflectivity, transmission};
}

void WaterColumn::add_fish(double t, const WaterSlice& s) noexcept {
  using sim_random::hash;
  const double L = cfg_.fish_length_m;
  const Eigen::Vector3d semi(kFishHalfLength * L, kFishHalfWidth * L, kFishHalfHeight * L);
  for (int i = 0; i < cfg_.fish; ++i) {
    const std::uint64_t k = hash(fish_key_, static_cast<std::uint64_t>(i));
    const double radius = cfg_.fish_path_radius_m * (0.75 + 0.5 * sim_random::uniform(hash(k, 1)));
    const double phase = 2.0 * kPi * sim_random::uniform(hash(k, 2));
    const double dir = (i % 2 == 0) ? 1.0 : -1.0;  // half of them swim the other way round
    const double a = radius > 0 ? phase + dir * cfg_.fish_speed_mps / radius * t : phase;
    const double z =
        cfg_.fish_height_m + kFishBobAmplitudeM * std::sin(2.0 * kPi * t / kFishBobPeriodS + phase);
    const Eigen::Vector3d c(fish_centre_.x() + radius * std::cos(a),
                            fish_centre_.y() + radius * std::sin(a), z);
    if (std::fabs((c - s.apex).dot(s.normal)) > semi.x() + s.body_reach_m) continue;
    if ((c - s.apex).norm() > s.range_m + semi.x()) continue;
    // Body axes: along the path's tangent, across it, up.
    Eigen::Matrix3d R;
    R.col(0) = dir * Eigen::Vector3d(-std::sin(a), std::cos(a), 0);
    R.col(2) = Eigen::Vector3d::UnitZ();
    R.col(1) = R.col(2).cross(R.col(0));
    const Eigen::Matrix3d to_unit = semi.cwiseInverse().asDiagonal() * R.transpose();
    add_body(c, to_unit, SurfaceKind::kFish, cfg_.fish_reflectivity, cfg_.fish_shadow);
  }
}

void WaterColumn::prepare(double t, const WaterSlice& s) noexcept {
  n_particles_ = 0;
  n_bodies_ = 0;
  overflow_ = 0;
  if (cfg_.particles_per_litre > 0)
    visit(particles_pop_, t, s, s.particle_reach_m, [&](const Eigen::Vector3d& p, double d) {
      if (n_particles_ >= kMaxParticles) {
        ++overflow_;
        return;
      }
      particles_[n_particles_++] = {p, cfg_.particle_reflectivity * size_factor(d), d};
    });
  if (cfg_.bubbles_per_litre > 0)
    visit(bubbles_pop_, t, s, s.body_reach_m, [&](const Eigen::Vector3d& p, double d) {
      add_body(p, Eigen::Matrix3d::Identity() * (2.0 / d), SurfaceKind::kBubble,
               cfg_.bubble_reflectivity, cfg_.bubble_shadow);
    });
  if (cfg_.fish > 0) add_fish(t, s);
}

bool WaterColumn::hit(const Eigen::Vector3d& o, const Eigen::Vector3d& d, double t_min,
                      double t_max, WaterHit* out) const noexcept {
  bool found = false;
  double best = t_max;
  for (int i = 0; i < n_bodies_; ++i) {
    const Body& b = bodies_[i];
    const Eigen::Vector3d ou = b.to_unit * (o - b.centre), du = b.to_unit * d;
    const double qa = du.squaredNorm(), qb = ou.dot(du), qc = ou.squaredNorm() - 1.0;
    if (qc <= 0) continue;  // the ray starts inside: no entry
    const double disc = qb * qb - qa * qc;
    if (disc < 0 || qb >= 0) continue;  // misses, or the body lies behind the origin
    const double tt = (-qb - std::sqrt(disc)) / qa;
    if (tt < t_min || tt >= best) continue;
    best = tt;
    found = true;
    out->t = tt;
    out->normal = (b.to_unit.transpose() * (ou + tt * du)).normalized();
    out->kind = b.kind;
    out->reflectivity = b.reflectivity;
    out->transmission = b.transmission;
  }
  return found;
}

}  // namespace echosight
