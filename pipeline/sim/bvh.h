#pragma once
// Bvh: bounding volume hierarchy over a TriangleMesh for the simulator's ray casts and
// distance queries. Built once (binned SAH: 16 bins per axis on the centroid bounds, leaves of
// at most 4 triangles), stored as a flat node array (a node's children are adjacent: left at
// `first`, right at `first + 1`), the triangles reordered into leaf order as (v0, e1, e2).
//
//  - intersect: the nearest hit in [t_min, t_max] (Moeller-Trumbore in double, both sides,
//    barycentric edges inclusive to 1e-12 so a ray through a shared edge hits one of the two
//    faces); near child first, far child pushed, subtrees beyond the best hit skipped.
//  - crossings: every crossing along the ray (odd = the origin is inside a closed mesh).
//  - closest: the nearest surface point (Ericson's closest point on a triangle), subtrees
//    further than the best so far skipped.
//
// Contract: the constructor allocates (and throws std::invalid_argument for a mesh with
// non-finite vertices or no faces); every query is const, noexcept, allocation-free (a fixed
// stack of 64 nodes: the build caps the depth at 60) and safe from any number of threads.
#include <Eigen/Geometry>
#include <cstdint>
#include <vector>

#include "pipeline/sim/triangle_mesh.h"

namespace echosight {

struct BvhHit {
  double t = 0;
  std::uint32_t face = 0;  // index into the mesh's faces
  double u = 0, v = 0;     // barycentrics of vertices 1 and 2
};

class Bvh {
 public:
  Bvh() = default;
  explicit Bvh(const TriangleMesh& mesh);

  bool intersect(const Eigen::Vector3d& o, const Eigen::Vector3d& d, double t_min, double t_max,
                 BvhHit* hit) const noexcept;
  int crossings(const Eigen::Vector3d& o, const Eigen::Vector3d& d) const noexcept;
  // Distance to the nearest surface point (infinity when none is closer than max_dist).
  double closest(const Eigen::Vector3d& p, double max_dist, std::uint32_t* face,
                 Eigen::Vector3d* point) const noexcept;

  const Eigen::AlignedBox3d& bounds() const { return bounds_; }
  std::size_t node_count() const { return nodes_.size(); }
  std::size_t triangle_count() const { return tris_.size(); }
  int depth() const { return depth_; }

 private:
  struct Node {
    double lo[3], hi[3];
    std::uint32_t first;  // leaf: first triangle; inner: left child (right = first + 1)
    std::uint32_t count;  // leaf: triangles (1..4); inner: 0
  };
  struct Tri {
    Eigen::Vector3d v0, e1, e2;
    std::uint32_t face;
  };
  static bool ray_triangle(const Tri& tr, const Eigen::Vector3d& o, const Eigen::Vector3d& d,
                           double* u, double* v, double* t) noexcept;
  void build(std::vector<std::uint32_t>& idx, std::uint32_t begin, std::uint32_t end,
             const std::vector<Eigen::AlignedBox3d>& boxes,
             const std::vector<Eigen::Vector3d>& centroids, int depth);

  std::vector<Node> nodes_;
  std::vector<Tri> tris_;
  Eigen::AlignedBox3d bounds_;
  int depth_ = 0;
};

}  // namespace echosight
