#pragma once
// Scene: the simulated tank in the base frame (sim_config.h): the gravel bed (a height field),
// the four side walls and the target objects (unions of exact-SDF primitives). It answers the
// geometric questions of the simulator and of the accuracy tests:
//  - signed_distance / distance: to the union surface, metres. Exact outside the objects for
//    the objects; the bed uses the tangent-plane approximation of gravel_bed.h; inside a solid
//    the union distance is the usual lower bound (exact unless the nearest surface point of the
//    enclosing solid is buried in another one, i.e. close to a junction).
//  - label_at: the part label of the nearest surface (scene_objects.h; bed and walls are 0).
//  - cast: first hit of a ray, and the bed behind an object (for the acoustic shadow).
//  - sample_surface: points on the union surface with labels (the ground truth).
//
// Contract: built once on the main thread (allocates, may throw std::invalid_argument), then
// immutable; every const member is noexcept where marked, allocation-free (but
// sample_surface) and safe to call from any number of threads at once.
#include <Eigen/Geometry>
#include <cstdint>
#include <vector>

#include "sim/gravel_bed.h"
#include "sim/scene_objects.h"
#include "sim/sdf_primitive.h"
#include "sim/sim_config.h"

namespace echosight {

struct TruthPoint {
  Eigen::Vector3d position = Eigen::Vector3d::Zero();  // base frame, metres
  std::uint8_t label = 0;                              // PartLabel
};

enum class SurfaceKind : std::uint8_t { kNone = 0, kBed, kWall, kObject };

struct RayHit {
  bool hit = false;
  double t = 0;                                       // distance along the ray, metres
  Eigen::Vector3d normal = Eigen::Vector3d::UnitZ();  // unit, outward of the solid hit
  std::uint8_t label = 0;
  SurfaceKind kind = SurfaceKind::kNone;
};

struct RayCast {
  RayHit first;       // nearest surface in [t_min, t_max]
  RayHit bed_behind;  // when `first` is an object or a wall: the bed further along, if in range
};

class Scene {
 public:
  Scene(const SimSceneConfig& cfg, std::uint64_t seed);

  double signed_distance(const Eigen::Vector3d& p) const noexcept;  // < 0 inside a solid
  double distance(const Eigen::Vector3d& p) const noexcept { return std::abs(signed_distance(p)); }
  int label_at(const Eigen::Vector3d& p) const noexcept;
  bool inside(const Eigen::Vector3d& p) const noexcept { return signed_distance(p) < 0; }

  // Ray o + t d, d unit, t in [t_min, t_max]. Hits are exact to 1e-8 m for objects and walls
  // and 1e-6 m (vertical) for the bed.
  void cast(const Eigen::Vector3d& o, const Eigen::Vector3d& d, double t_min, double t_max,
            RayCast* out) const noexcept;

  // Points on the union surface about spacing_m apart (shell-projection for the objects, a
  // grid for bed and walls); points buried in another solid are left out.
  std::vector<TruthPoint> sample_surface(double spacing_m) const;

  const SimSceneConfig& config() const { return cfg_; }
  const GravelBed& bed() const { return bed_; }
  const std::vector<SdfPrimitive>& primitives() const { return prims_; }
  // Box around all target objects (or the tank's middle third when there are none).
  const Eigen::AlignedBox3d& objects_box() const { return objects_box_; }

 private:
  double objects_sdf(const Eigen::Vector3d& p, int* nearest) const noexcept;
  double walls_sdf(const Eigen::Vector3d& p) const noexcept;
  bool cast_objects(const Eigen::Vector3d& o, const Eigen::Vector3d& d, double t_min, double t_max,
                    RayHit* hit) const noexcept;
  bool cast_walls(const Eigen::Vector3d& o, const Eigen::Vector3d& d, double t_min, double t_max,
                  RayHit* hit) const noexcept;
  bool on_union_surface(const Eigen::Vector3d& q, int own_primitive) const noexcept;

  SimSceneConfig cfg_;
  GravelBed bed_;
  std::vector<SdfPrimitive> prims_;
  Eigen::AlignedBox3d objects_box_;
};

}  // namespace echosight
