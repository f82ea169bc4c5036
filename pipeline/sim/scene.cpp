#include "sim/scene.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

namespace echosight {

namespace {
constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kDeg = 3.14159265358979323846 / 180.0;

Eigen::Isometry3d placement(double x, double y, double z, double yaw_deg) {
  Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
  t.linear() = Eigen::AngleAxisd(yaw_deg * kDeg, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  t.translation() = Eigen::Vector3d(x, y, z);
  return t;
}

// Slab test: the part of [t0, t1] the ray spends inside the box.
bool ray_box(const Eigen::Vector3d& o, const Eigen::Vector3d& d, const Eigen::AlignedBox3d& box,
             double* t0, double* t1) {
  for (int i = 0; i < 3; ++i) {
    if (d[i] == 0) {
      if (o[i] < box.min()[i] || o[i] > box.max()[i]) return false;
      continue;
    }
    const double inv = 1.0 / d[i];
    double a = (box.min()[i] - o[i]) * inv, b = (box.max()[i] - o[i]) * inv;
    if (a > b) std::swap(a, b);
    *t0 = std::max(*t0, a);
    *t1 = std::min(*t1, b);
    if (*t0 > *t1) return false;
  }
  return true;
}
}  // namespace

Scene::Scene(const SimSceneConfig& cfg, std::uint64_t seed) : cfg_(cfg), bed_(cfg, seed) {
  if (cfg.airplane)
    add_airplane(placement(cfg.airplane_x_m, cfg.airplane_y_m,
                           cfg.bed_thickness_m - cfg.airplane_sink_m, cfg.airplane_yaw_deg),
                 cfg.airplane_length_m, &prims_);
  if (cfg.ship)
    add_ship(placement(cfg.ship_x_m, cfg.ship_y_m, cfg.bed_thickness_m - cfg.ship_sink_m,
                       cfg.ship_yaw_deg),
             cfg.ship_length_m, &prims_);
  objects_box_.setEmpty();
  for (const SdfPrimitive& p : prims_) {
    Eigen::Vector3d lo, hi;
    p.bounds(&lo, &hi);
    objects_box_.extend(lo);
    objects_box_.extend(hi);
  }
  if (prims_.empty()) {
    objects_box_.min() =
        Eigen::Vector3d(cfg.tank_length_m / 3, cfg.tank_width_m / 3, bed_.min_height());
    objects_box_.max() =
        Eigen::Vector3d(2 * cfg.tank_length_m / 3, 2 * cfg.tank_width_m / 3, bed_.max_height());
  }
}

double Scene::objects_sdf(const Eigen::Vector3d& p, int* nearest) const noexcept {
  double best = kInf;
  int arg = -1;
  for (std::size_t i = 0; i < prims_.size(); ++i) {
    const SdfPrimitive& s = prims_[i];
    // sdf >= |p - c| - R: a primitive whose bounding sphere is further than the best is skipped.
    if ((p - s.bound_centre).norm() - s.bound_radius >= best) continue;
    const double d = s.sdf(p);
    if (d < best) {
      best = d;
      arg = static_cast<int>(i);
    }
  }
  if (nearest) *nearest = arg;
  return best;
}

double Scene::walls_sdf(const Eigen::Vector3d& p) const noexcept {
  if (!cfg_.tank_walls) return kInf;
  return std::min(std::min(p.x(), cfg_.tank_length_m - p.x()),
                  std::min(p.y(), cfg_.tank_width_m - p.y()));
}

double Scene::signed_distance(const Eigen::Vector3d& p) const noexcept {
  return std::min(std::min(objects_sdf(p, nullptr), bed_.signed_distance(p)), walls_sdf(p));
}

int Scene::label_at(const Eigen::Vector3d& p) const noexcept {
  int nearest = -1;
  const double d_obj = objects_sdf(p, &nearest);
  const double d_rest = std::min(bed_.signed_distance(p), walls_sdf(p));
  if (nearest >= 0 && d_obj < d_rest) return prims_[static_cast<std::size_t>(nearest)].label;
  return kLabelNone;
}

bool Scene::cast_objects(const Eigen::Vector3d& o, const Eigen::Vector3d& d, double t_min,
                         double t_max, RayHit* hit) const noexcept {
  if (prims_.empty()) return false;
  double b0 = t_min, b1 = t_max;
  if (!ray_box(o, d, objects_box_, &b0, &b1)) return false;
  // The first entry into a union is the earliest entry into any of its members.
  double best = b1;
  int arg = -1;
  for (std::size_t i = 0; i < prims_.size(); ++i) {
    double t;
    if (prims_[i].intersect(o, d, b0, best, &t) && t <= best) {
      best = t;
      arg = static_cast<int>(i);
    }
  }
  if (arg < 0) return false;
  const SdfPrimitive& s = prims_[static_cast<std::size_t>(arg)];
  hit->hit = true;
  hit->t = best;
  hit->normal = s.gradient(o + best * d);
  hit->label = s.label;
  hit->kind = SurfaceKind::kObject;
  return true;
}

bool Scene::cast_walls(const Eigen::Vector3d& o, const Eigen::Vector3d& d, double t_min,
                       double t_max, RayHit* hit) const noexcept {
  if (!cfg_.tank_walls) return false;
  double best = kInf;
  Eigen::Vector3d n = Eigen::Vector3d::Zero();
  const double ext[2] = {cfg_.tank_length_m, cfg_.tank_width_m};
  for (int i = 0; i < 2; ++i) {
    if (d[i] == 0) continue;
    const double wall = d[i] > 0 ? ext[i] : 0.0;
    const double t = (wall - o[i]) / d[i];
    if (t >= t_min && t <= t_max && t < best) {
      best = t;
      n = Eigen::Vector3d::Zero();
      n[i] = d[i] > 0 ? -1.0 : 1.0;  // the wall solid's outward normal faces the water
    }
  }
  if (best == kInf) return false;
  const double z = o.z() + best * d.z();
  if (z > cfg_.water_level_m || z < 0) return false;
  hit->hit = true;
  hit->t = best;
  hit->normal = n;
  hit->label = kLabelNone;
  hit->kind = SurfaceKind::kWall;
  return true;
}

void Scene::cast(const Eigen::Vector3d& o, const Eigen::Vector3d& d, double t_min, double t_max,
                 RayCast* out) const noexcept {
  *out = RayCast{};
  RayHit bed;
  double tb;
  if (bed_.intersect(o, d, t_min, t_max, &tb)) {
    const Eigen::Vector3d p = o + tb * d;
    bed.hit = true;
    bed.t = tb;
    bed.normal = bed_.normal(p.x(), p.y());
    bed.kind = SurfaceKind::kBed;
  }
  const double limit = bed.hit ? bed.t : t_max;
  RayHit obj, wall;
  cast_objects(o, d, t_min, limit, &obj);
  cast_walls(o, d, t_min, obj.hit ? obj.t : limit, &wall);
  if (wall.hit) {
    out->first = wall;  // nothing lies behind a wall
  } else if (obj.hit) {
    out->first = obj;
    out->bed_behind = bed;
  } else {
    out->first = bed;
  }
}

bool Scene::on_union_surface(const Eigen::Vector3d& q, int own) const noexcept {
  for (std::size_t j = 0; j < prims_.size(); ++j)
    if (static_cast<int>(j) != own && prims_[j].sdf(q) < 0) return false;
  if (bed_.signed_distance(q) < 0) return false;
  if (walls_sdf(q) < 0 || q.z() > cfg_.water_level_m) return false;
  return true;
}

std::vector<TruthPoint> Scene::sample_surface(double s) const {
  if (!(s > 0)) throw std::invalid_argument("sample_surface: spacing must be > 0");
  std::vector<TruthPoint> out;
  // Objects: grid points within half a spacing of a primitive's surface, projected onto it
  // along the (exact) gradient: about one point per spacing^2 of area.
  for (std::size_t i = 0; i < prims_.size(); ++i) {
    const SdfPrimitive& prim = prims_[i];
    Eigen::Vector3d lo, hi;
    prim.bounds(&lo, &hi);
    lo.array() -= s;
    hi.array() += s;
    const Eigen::Vector3i n = ((hi - lo) / s).array().ceil().cast<int>();
    for (int iz = 0; iz <= n.z(); ++iz)
      for (int iy = 0; iy <= n.y(); ++iy)
        for (int ix = 0; ix <= n.x(); ++ix) {
          Eigen::Vector3d g = lo + s * Eigen::Vector3d(ix, iy, iz);
          const double d = prim.sdf(g);
          if (std::fabs(d) >= 0.5 * s) continue;
          Eigen::Vector3d q = g - d * prim.gradient(g);
          q -= prim.sdf(q) * prim.gradient(q);
          if (std::fabs(prim.sdf(q)) > 1e-8 || !on_union_surface(q, static_cast<int>(i))) continue;
          out.push_back({q, prim.label});
        }
  }
  // Bed: a grid in x, y; points under an object are buried.
  const double L = cfg_.tank_length_m, W = cfg_.tank_width_m;
  for (double y = 0.5 * s; y < W; y += s)
    for (double x = 0.5 * s; x < L; x += s) {
      const Eigen::Vector3d q(x, y, bed_.height(x, y));
      if (objects_sdf(q, nullptr) < 0) continue;
      out.push_back({q, kLabelNone});
    }
  // Walls: from the gravel up to the water line.
  if (cfg_.tank_walls) {
    for (int w = 0; w < 4; ++w) {
      const bool along_x = w < 2;  // walls y = 0 and y = W run along x
      const double len = along_x ? L : W;
      for (double u = 0.5 * s; u < len; u += s) {
        const double x = along_x ? u : (w == 2 ? 0.0 : L);
        const double y = along_x ? (w == 0 ? 0.0 : W) : u;
        for (double z = bed_.height(x, y); z <= cfg_.water_level_m; z += s) {
          const Eigen::Vector3d q(x, y, z);
          if (objects_sdf(q, nullptr) < 0) continue;
          out.push_back({q, kLabelNone});
        }
      }
    }
  }
  return out;
}

}  // namespace echosight
