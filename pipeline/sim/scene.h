#pragma once
// Scene: the simulated tank in the base frame (sim_config.h): the gravel bed (a height field),
// the four side walls and the target objects: the procedural airplane and ship (unions of
// exact-SDF primitives, ray cast as their tessellated triangle meshes through a BVH unless
// objects_as_meshes is off) and user meshes from STL / OBJ / PLY files (BVH; their distance is
// the BVH's nearest point, signed by ray parity, so they should be closed). It answers the
// geometric questions of the simulator and of the accuracy tests:
//  - signed_distance / distance: to the union surface, metres. Exact outside the objects for
//    the objects; the bed uses the tangent-plane approximation of gravel_bed.h; inside a solid
//    the union distance is the usual lower bound (exact unless the nearest surface point of the
//    enclosing solid is buried in another one, i.e. close to a junction).
//  - label_at: the part label of the nearest surface (scene_objects.h; bed and walls are 0).
//  - cast: first hit of a ray, and the bed behind an object (for the acoustic shadow).
//  - sample_surface: points on the union surface with labels (the ground truth).
//
//
// A removed object (SimSceneConfig::remove): every query describes the scene at the end of the
// scan, without it, except cast(..., with_removed = true), the frames before its removal.
//
// Contract: built once on the main thread (allocates, may throw std::invalid_argument), then
// immutable; every const member is noexcept where marked, allocation-free (but
// sample_surface) and safe to call from any number of threads at once.
#include <Eigen/Geometry>
#include <cstdint>
#include <string>
#include <vector>

#include "pipeline/sim/bvh.h"
#include "pipeline/sim/gravel_bed.h"
#include "pipeline/sim/scene_objects.h"
#include "pipeline/sim/sdf_primitive.h"
#include "pipeline/sim/sim_config.h"
#include "pipeline/sim/triangle_mesh.h"

namespace echosight {

// Object ids: 0 bed / walls / nothing, 1 the airplane, 2 the ship, 3 + i the i-th user mesh.
constexpr std::uint8_t kObjectNone = 0, kObjectAirplane = 1, kObjectShip = 2, kObjectFirstMesh = 3;

struct TruthPoint {
  Eigen::Vector3d position = Eigen::Vector3d::Zero();  // base frame, metres
  std::uint8_t label = 0;                              // PartLabel
  std::uint8_t object = 0;                             // object id (above)
};

// kParticle, kBubble, kFish: not scene surfaces but the water column's echoes (water_column.h),
// named in the renderer's per-beam truth when one is a beam's first echo.
enum class SurfaceKind : std::uint8_t {
  kNone = 0,
  kBed,
  kWall,
  kObject,
  kParticle,
  kBubble,
  kFish
};

struct RayHit {
  bool hit = false;
  double t = 0;                                       // distance along the ray, metres
  Eigen::Vector3d normal = Eigen::Vector3d::UnitZ();  // unit, outward of the solid hit
  std::uint8_t label = 0;
  SurfaceKind kind = SurfaceKind::kNone;
  std::uint8_t object = 0;  // object id (kObjectNone for bed and walls)
};

// One ray-cast triangle mesh of the scene.
struct SceneMesh {
  TriangleMesh mesh;
  Bvh bvh;
  std::uint8_t object = 0;  // object id
  bool procedural = false;  // tessellated from primitives (their SDFs are the truth)
  std::vector<std::uint32_t> face_primitive;  // procedural: the primitive each face came from
};

struct RayCast {
  RayHit first;       // nearest surface in [t_min, t_max]
  RayHit bed_behind;  // when `first` is an object or a wall: the bed further along, if in range
};

class Scene {
 public:
  // Loads the user meshes (MeshError naming the file), relative paths against base_dir.
  Scene(const SimSceneConfig& cfg, std::uint64_t seed, const std::string& base_dir = "");

  double signed_distance(const Eigen::Vector3d& p) const noexcept;  // < 0 inside a solid
  double distance(const Eigen::Vector3d& p) const noexcept { return std::abs(signed_distance(p)); }
  int label_at(const Eigen::Vector3d& p) const noexcept;
  bool inside(const Eigen::Vector3d& p) const noexcept { return signed_distance(p) < 0; }

  // Ray o + t d, d unit, t in [t_min, t_max]. Hits are exact to 1e-8 m for objects and walls
  // and 1e-6 m (vertical) for the bed. with_removed: the removed object is still there.
  void cast(const Eigen::Vector3d& o, const Eigen::Vector3d& d, double t_min, double t_max,
            RayCast* out, bool with_removed = false) const noexcept;
  // The removed object's id (kObjectNone: none) and the scan time it goes, seconds.
  std::uint8_t removed_object() const { return removed_; }
  double removed_at_s() const { return cfg_.remove_at_s; }
  // Simulation only, before the first query: the time remove_after_pass stands for.
  void set_removed_at_s(double t_s) noexcept { cfg_.remove_at_s = t_s; }
  // Whether the removed object is still in the tank at scan time t_s.
  bool removed_present(double t_s) const noexcept {
    return removed_ != kObjectNone && t_s < cfg_.remove_at_s;
  }

  // Points on the union surface about spacing_m apart (shell-projection for the objects, a
  // grid for bed and walls); points buried in another solid are left out.
  std::vector<TruthPoint> sample_surface(double spacing_m) const;

  const SimSceneConfig& config() const { return cfg_; }
  const GravelBed& bed() const { return bed_; }
  const std::vector<SdfPrimitive>& primitives() const { return prims_; }
  const std::vector<SceneMesh>& meshes() const { return meshes_; }
  // Object id of primitive i (kObjectAirplane or kObjectShip).
  std::uint8_t primitive_object(std::size_t i) const { return prim_object_[i]; }
  int object_at(const Eigen::Vector3d& p) const noexcept;  // object id of the nearest surface
  std::size_t triangle_count() const;                      // over all ray-cast meshes
  // Box around all target objects (or the tank's middle third when there are none).
  const Eigen::AlignedBox3d& objects_box() const { return objects_box_; }

 private:
  double objects_sdf(const Eigen::Vector3d& p, int* nearest) const noexcept;
  // User meshes (not procedural): distance signed by ray parity; nearest mesh and face.
  double user_meshes_sdf(const Eigen::Vector3d& p, int* mesh, std::uint32_t* face) const noexcept;
  bool inside_user_mesh(const Eigen::Vector3d& p, int skip) const noexcept;
  void place_procedural(const SimSceneConfig& cfg);
  void load_user_meshes(const SimSceneConfig& cfg, const std::string& base_dir);
  double walls_sdf(const Eigen::Vector3d& p) const noexcept;
  bool cast_objects(const Eigen::Vector3d& o, const Eigen::Vector3d& d, double t_min, double t_max,
                    std::uint8_t skip, RayHit* hit) const noexcept;
  bool cast_walls(const Eigen::Vector3d& o, const Eigen::Vector3d& d, double t_min, double t_max,
                  RayHit* hit) const noexcept;
  bool on_union_surface(const Eigen::Vector3d& q, int own_primitive,
                        int own_mesh = -1) const noexcept;

  SimSceneConfig cfg_;
  GravelBed bed_;
  std::vector<SdfPrimitive> prims_;
  std::vector<std::uint8_t> prim_object_;
  std::vector<SceneMesh> meshes_;
  Eigen::AlignedBox3d objects_box_;
  std::uint8_t removed_ = kObjectNone;  // left out of every query but cast(with_removed)
};

}  // namespace echosight
