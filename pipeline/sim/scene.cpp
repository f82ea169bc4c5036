#include "pipeline/sim/scene.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <limits>
#include <stdexcept>

#include "pipeline/geometry/angles.h"
#include "pipeline/sim/mesh_io.h"
#include "pipeline/sim/primitive_mesh.h"

namespace echosight {

namespace {
constexpr double kInf = std::numeric_limits<double>::infinity();

// Roll about x, then pitch about y, then yaw about z.
Eigen::Matrix3d tilt_yaw(double yaw_deg, double pitch_deg, double roll_deg) {
  return (Eigen::AngleAxisd(yaw_deg * kDeg, Eigen::Vector3d::UnitZ()) *
          Eigen::AngleAxisd(pitch_deg * kDeg, Eigen::Vector3d::UnitY()) *
          Eigen::AngleAxisd(roll_deg * kDeg, Eigen::Vector3d::UnitX()))
      .toRotationMatrix();
}

Eigen::Isometry3d placement(const Eigen::Matrix3d& rot, const Eigen::Vector3d& t) {
  Eigen::Isometry3d p = Eigen::Isometry3d::Identity();
  p.linear() = rot;
  p.translation() = t;
  return p;
}

// Exact lowest z of a primitive (its support in -z).
double lowest_z(const SdfPrimitive& p) {
  switch (p.kind) {
    case SdfPrimitive::Kind::kCapsule:
      return std::min(p.a.z(), p.b.z()) - p.ra;
    case SdfPrimitive::Kind::kRoundCone:
      return std::min(p.a.z() - p.ra, p.b.z() - p.rb);
    case SdfPrimitive::Kind::kRoundBox:
      return p.a.z() - p.to_local.col(2).cwiseAbs().dot(p.half) - p.ra;
  }
  return 0;
}

// A fixed, irrational-looking direction for the parity test (no axis-aligned degeneracies).
const Eigen::Vector3d kParityDir = Eigen::Vector3d(0.2672612, 0.5345225, 0.8017837).normalized();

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

Scene::Scene(const SimSceneConfig& cfg, std::uint64_t seed, const std::string& base_dir)
    : cfg_(cfg), bed_(cfg, seed) {
  if (!cfg.remove.empty()) {
    const int id = sim_object_id(cfg, cfg.remove);
    if (id < 0)
      throw std::invalid_argument("sim.scene.remove: '" + cfg.remove +
                                  "' is not an object of the scene");
    if ((cfg.remove_at_s >= 0) == (cfg.remove_after_pass > 0))
      throw std::invalid_argument(
          "sim.scene.remove: set exactly one of remove_at_s and remove_after_pass");
    removed_ = static_cast<std::uint8_t>(id);
  }
  place_procedural(cfg);
  load_user_meshes(cfg, base_dir);
  objects_box_.setEmpty();
  for (const SdfPrimitive& p : prims_) {
    Eigen::Vector3d lo, hi;
    p.bounds(&lo, &hi);
    objects_box_.extend(lo);
    objects_box_.extend(hi);
  }
  for (const SceneMesh& m : meshes_) objects_box_.extend(m.bvh.bounds());
  if (objects_box_.isEmpty()) {
    objects_box_.min() =
        Eigen::Vector3d(cfg.tank_length_m / 3, cfg.tank_width_m / 3, bed_.min_height());
    objects_box_.max() =
        Eigen::Vector3d(2 * cfg.tank_length_m / 3, 2 * cfg.tank_width_m / 3, bed_.max_height());
  }
}

void Scene::place_procedural(const SimSceneConfig& cfg) {
  // Each object is built rotated about its own origin first, to find its lowest point, then
  // again at the position that puts that point `sink` under the mean gravel top.
  struct Obj {
    bool on;
    double x, y, yaw, pitch, roll, length, sink;
    std::uint8_t id;
    void (*add)(const Eigen::Isometry3d&, double, std::vector<SdfPrimitive>*);
  };
  const Obj objs[] = {
      {cfg.airplane, cfg.airplane_x_m, cfg.airplane_y_m, cfg.airplane_yaw_deg,
       cfg.airplane_pitch_deg, cfg.airplane_roll_deg, cfg.airplane_length_m, cfg.airplane_sink_m,
       kObjectAirplane, &add_airplane},
      {cfg.ship, cfg.ship_x_m, cfg.ship_y_m, cfg.ship_yaw_deg, cfg.ship_pitch_deg,
       cfg.ship_roll_deg, cfg.ship_length_m, cfg.ship_sink_m, kObjectShip, &add_ship},
  };
  for (const Obj& o : objs) {
    if (!o.on) continue;
    const Eigen::Matrix3d rot = tilt_yaw(o.yaw, o.pitch, o.roll);
    double low = 0;  // upright objects: their origin is their lowest point
    if (o.pitch != 0 || o.roll != 0) {
      std::vector<SdfPrimitive> probe;
      o.add(placement(rot, Eigen::Vector3d::Zero()), o.length, &probe);
      low = kInf;
      for (const SdfPrimitive& p : probe) low = std::min(low, lowest_z(p));
    }
    const std::size_t first = prims_.size();
    o.add(placement(rot, Eigen::Vector3d(o.x, o.y, cfg.bed_thickness_m - o.sink - low)), o.length,
          &prims_);
    prim_object_.resize(prims_.size(), o.id);
    if (cfg.objects_as_meshes) {
      SceneMesh sm;
      for (std::size_t i = first; i < prims_.size(); ++i) {
        sm.mesh.append(tessellate_primitive(prims_[i], cfg.mesh_tolerance_m));
        sm.face_primitive.resize(sm.mesh.faces.size(), static_cast<std::uint32_t>(i));
      }
      sm.bvh = Bvh(sm.mesh);
      sm.object = o.id;
      sm.procedural = true;
      meshes_.push_back(std::move(sm));
    }
  }
}

namespace {

// A mesh larger than the tank is almost always a file in other units (CAD exports in
// millimetres): scanning it would put the probe inside the object, and the renderer would
// crawl through every frame. Refused here, by name, with the key that fixes it.
void check_mesh_fits_tank(const TriangleMesh& mesh, const SimMeshObject& mo, std::size_t index,
                          const SimSceneConfig& cfg) {
  Eigen::AlignedBox3d box;
  for (const Eigen::Vector3d& v : mesh.vertices) box.extend(v);
  const Eigen::Vector3d size = box.sizes();
  const double largest = size.maxCoeff();
  const double room = std::max(cfg.tank_length_m, cfg.tank_width_m);
  if (std::isfinite(largest) && largest <= room) return;
  char what[512];
  std::snprintf(what, sizeof what,
                "sim.scene.mesh_%zu (%s): %.3g x %.3g x %.3g m after scale %g, larger than the "
                "%.3g x %.3g m tank; a file in millimetres needs sim.scene.mesh_%zu.scale = 0.001",
                index, mo.path.c_str(), size.x(), size.y(), size.z(), mo.scale, cfg.tank_length_m,
                cfg.tank_width_m, index);
  throw MeshError(what);
}

}  // namespace

void Scene::load_user_meshes(const SimSceneConfig& cfg, const std::string& base_dir) {
  for (std::size_t i = 0; i < cfg.meshes.size(); ++i) {
    const SimMeshObject& mo = cfg.meshes[i];
    std::filesystem::path path(mo.path);
    if (path.is_relative() && !base_dir.empty()) path = std::filesystem::path(base_dir) / path;
    MeshLoadOptions opt;
    opt.default_label = static_cast<std::uint8_t>(mo.default_label);
    SceneMesh sm;
    sm.mesh = load_mesh(path.string(), opt);
    if (mo.label >= 0)
      std::fill(sm.mesh.labels.begin(), sm.mesh.labels.end(), static_cast<std::uint8_t>(mo.label));
    const Eigen::Matrix3d rot = tilt_yaw(mo.yaw_deg, mo.pitch_deg, mo.roll_deg);
    sm.mesh.transform(placement(rot, Eigen::Vector3d::Zero()), mo.scale);
    check_mesh_fits_tank(sm.mesh, mo, i, cfg);
    double z = mo.z_m;
    if (std::isnan(z)) {  // rest on the bed
      double low = kInf;
      for (const Eigen::Vector3d& v : sm.mesh.vertices) low = std::min(low, v.z());
      z = cfg.bed_thickness_m - mo.sink_m - low;
    }
    sm.mesh.transform(placement(Eigen::Matrix3d::Identity(), Eigen::Vector3d(mo.x_m, mo.y_m, z)));
    sm.bvh = Bvh(sm.mesh);
    sm.object = static_cast<std::uint8_t>(kObjectFirstMesh + i);
    meshes_.push_back(std::move(sm));
  }
}

std::size_t Scene::triangle_count() const {
  std::size_t n = 0;
  for (const SceneMesh& m : meshes_) n += m.mesh.faces.size();
  return n;
}

double Scene::user_meshes_sdf(const Eigen::Vector3d& p, int* mesh,
                              std::uint32_t* face) const noexcept {
  double best = kInf;
  for (std::size_t i = 0; i < meshes_.size(); ++i) {
    const SceneMesh& m = meshes_[i];
    if (m.procedural || m.object == removed_) continue;
    if (m.bvh.bounds().exteriorDistance(p) >= best) continue;
    std::uint32_t f = 0;
    const double d = m.bvh.closest(p, best, &f, nullptr);
    if (d < best) {
      best = d;
      if (mesh) *mesh = static_cast<int>(i);
      if (face) *face = f;
    }
  }
  if (best < kInf && mesh && *mesh >= 0 &&
      (meshes_[static_cast<std::size_t>(*mesh)].bvh.crossings(p, kParityDir) & 1))
    best = -best;
  return best;
}

bool Scene::inside_user_mesh(const Eigen::Vector3d& p, int skip) const noexcept {
  for (std::size_t i = 0; i < meshes_.size(); ++i) {
    const SceneMesh& m = meshes_[i];
    if (m.procedural || m.object == removed_ || static_cast<int>(i) == skip ||
        !m.bvh.bounds().contains(p))
      continue;
    if (m.bvh.crossings(p, kParityDir) & 1) return true;
  }
  return false;
}

double Scene::objects_sdf(const Eigen::Vector3d& p, int* nearest) const noexcept {
  double best = kInf;
  int arg = -1;
  for (std::size_t i = 0; i < prims_.size(); ++i) {
    const SdfPrimitive& s = prims_[i];
    if (prim_object_[i] == removed_) continue;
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
  int mesh = -1;
  const double dm = user_meshes_sdf(p, &mesh, nullptr);
  return std::min(std::min(std::min(objects_sdf(p, nullptr), dm), bed_.signed_distance(p)),
                  walls_sdf(p));
}

int Scene::label_at(const Eigen::Vector3d& p) const noexcept {
  int nearest = -1, mesh = -1;
  std::uint32_t face = 0;
  const double d_obj = objects_sdf(p, &nearest);
  const double d_mesh = user_meshes_sdf(p, &mesh, &face);
  const double d_rest = std::min(bed_.signed_distance(p), walls_sdf(p));
  if (mesh >= 0 && d_mesh < d_obj && d_mesh < d_rest)
    return meshes_[static_cast<std::size_t>(mesh)].mesh.labels[face];
  if (nearest >= 0 && d_obj < d_rest) return prims_[static_cast<std::size_t>(nearest)].label;
  return kLabelNone;
}

int Scene::object_at(const Eigen::Vector3d& p) const noexcept {
  int nearest = -1, mesh = -1;
  const double d_obj = objects_sdf(p, &nearest);
  const double d_mesh = user_meshes_sdf(p, &mesh, nullptr);
  const double d_rest = std::min(bed_.signed_distance(p), walls_sdf(p));
  if (mesh >= 0 && d_mesh < d_obj && d_mesh < d_rest)
    return meshes_[static_cast<std::size_t>(mesh)].object;
  if (nearest >= 0 && d_obj < d_rest) return prim_object_[static_cast<std::size_t>(nearest)];
  return kObjectNone;
}

bool Scene::cast_objects(const Eigen::Vector3d& o, const Eigen::Vector3d& d, double t_min,
                         double t_max, std::uint8_t skip, RayHit* hit) const noexcept {
  if (prims_.empty() && meshes_.empty()) return false;
  double b0 = t_min, b1 = t_max;
  if (!ray_box(o, d, objects_box_, &b0, &b1)) return false;
  // The first entry into a union is the earliest entry into any of its members.
  double best = b1;
  bool found = false;
  if (!cfg_.objects_as_meshes) {
    int arg = -1;
    for (std::size_t i = 0; i < prims_.size(); ++i) {
      double t;
      if (prim_object_[i] == skip) continue;
      if (prims_[i].intersect(o, d, b0, best, &t) && t <= best) {
        best = t;
        arg = static_cast<int>(i);
      }
    }
    if (arg >= 0) {
      const SdfPrimitive& s = prims_[static_cast<std::size_t>(arg)];
      hit->hit = true;
      hit->t = best;
      hit->normal = s.gradient(o + best * d);
      hit->label = s.label;
      hit->kind = SurfaceKind::kObject;
      hit->object = prim_object_[static_cast<std::size_t>(arg)];
      found = true;
    }
  }
  for (const SceneMesh& m : meshes_) {
    BvhHit h;
    if (m.object == skip || !m.bvh.intersect(o, d, b0, best, &h)) continue;
    if (m.procedural) {
      // The BVH finds the face; Newton steps on its primitive's exact SDF put the hit on the
      // true surface (the chords lie up to mesh_tolerance_m inside it), the SDF gradient gives
      // the exact normal. Kept only if it converges close by (not at grazing silhouettes).
      const SdfPrimitive& prim = prims_[m.face_primitive[h.face]];
      double t = h.t;
      for (int it = 0; it < 4; ++it) {
        const Eigen::Vector3d q = o + t * d;
        const double f = prim.sdf(q), slope = prim.gradient(q).dot(d);
        if (std::fabs(f) < 1e-10 || slope > -0.02) break;
        t -= f / slope;
      }
      const Eigen::Vector3d q = o + t * d;
      if (std::fabs(prim.sdf(q)) < 1e-9 && std::fabs(t - h.t) < 1e-3 && t >= b0 && t <= best) {
        best = t;
        found = true;
        hit->hit = true;
        hit->t = t;
        hit->normal = prim.gradient(q);
        hit->label = prim.label;
        hit->kind = SurfaceKind::kObject;
        hit->object = m.object;
        continue;
      }
    }
    best = h.t;
    found = true;
    const auto& f = m.mesh.faces[h.face];
    Eigen::Vector3d n;
    if (!m.mesh.vertex_normals.empty()) {
      n = (1 - h.u - h.v) * m.mesh.vertex_normals[f[0]] + h.u * m.mesh.vertex_normals[f[1]] +
          h.v * m.mesh.vertex_normals[f[2]];
    } else {
      n = (m.mesh.vertices[f[1]] - m.mesh.vertices[f[0]])
              .cross(m.mesh.vertices[f[2]] - m.mesh.vertices[f[0]]);
    }
    n.normalize();
    if (m.mesh.vertex_normals.empty() && n.dot(d) > 0) n = -n;  // face the ray
    hit->hit = true;
    hit->t = h.t;
    hit->normal = n;
    hit->label = m.mesh.labels[h.face];
    hit->kind = SurfaceKind::kObject;
    hit->object = m.object;
  }
  return found;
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
                 RayCast* out, bool with_removed) const noexcept {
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
  // kObjectNone matches no object: nothing is skipped.
  cast_objects(o, d, t_min, limit, with_removed ? kObjectNone : removed_, &obj);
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

bool Scene::on_union_surface(const Eigen::Vector3d& q, int own, int own_mesh) const noexcept {
  for (std::size_t j = 0; j < prims_.size(); ++j)
    if (static_cast<int>(j) != own && prim_object_[j] != removed_ && prims_[j].sdf(q) < 0)
      return false;
  if (inside_user_mesh(q, own_mesh)) return false;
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
    if (prim_object_[i] == removed_) continue;  // the truth is the scene at the end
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
          out.push_back({q, prim.label, prim_object_[i]});
        }
  }
  // User meshes: each triangle split into k^2 similar ones of about spacing^2 area each (finer
  // for slivers: at most 3 spacings along the longest edge), one point at each centroid.
  for (std::size_t mi = 0; mi < meshes_.size(); ++mi) {
    const SceneMesh& m = meshes_[mi];
    if (m.procedural || m.object == removed_) continue;
    for (std::size_t f = 0; f < m.mesh.faces.size(); ++f) {
      const Eigen::Vector3d& a = m.mesh.vertices[m.mesh.faces[f][0]];
      const Eigen::Vector3d e1 = m.mesh.vertices[m.mesh.faces[f][1]] - a;
      const Eigen::Vector3d e2 = m.mesh.vertices[m.mesh.faces[f][2]] - a;
      const double longest = std::max({e1.norm(), e2.norm(), (e2 - e1).norm()});
      const double area = 0.5 * e1.cross(e2).norm();
      const int k = std::max(
          1, static_cast<int>(std::ceil(std::max(std::sqrt(area) / s, longest / (3 * s)))));
      for (int i = 0; i < k; ++i)
        for (int j = 0; j + i < k; ++j)
          for (int up = 0; up < (i + j + 1 < k ? 2 : 1); ++up) {
            // Sub-triangle (i, j) pointing up or down: centroid in barycentric units of 1/k.
            const double u = up ? (i + 2.0 / 3) / k : (i + 1.0 / 3) / k;
            const double v = up ? (j + 2.0 / 3) / k : (j + 1.0 / 3) / k;
            const Eigen::Vector3d q = a + u * e1 + v * e2;
            if (!on_union_surface(q, -1, static_cast<int>(mi))) continue;
            out.push_back({q, m.mesh.labels[f], m.object});
          }
    }
  }
  // Bed: a grid in x, y; points under an object are buried.
  const double L = cfg_.tank_length_m, W = cfg_.tank_width_m;
  for (double y = 0.5 * s; y < W; y += s)
    for (double x = 0.5 * s; x < L; x += s) {
      const Eigen::Vector3d q(x, y, bed_.height(x, y));
      if (objects_sdf(q, nullptr) < 0 || inside_user_mesh(q, -1)) continue;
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
          if (objects_sdf(q, nullptr) < 0 || inside_user_mesh(q, -1)) continue;
          out.push_back({q, kLabelNone});
        }
      }
    }
  }
  return out;
}

}  // namespace echosight
