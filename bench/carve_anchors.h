#pragma once
// OctoMap as the carving bench's anchor, in its own translation unit so OctoMap's headers stay
// out of the others and a missing OctoMap only drops the anchor. Each mode feeds the same rays
// as ours, frame by frame, into a fresh octomap::OcTree at the map's resolution:
//   kRayKeys          per ray: computeRayKeys(start, end) + updateNode(key, false) for each free
//                     cell, and updateNode(end, true) when the ray ended on an echo. What
//                     OcTree::insertRay / integrateMissOnRay do per ray, with each beam's own
//                     start (our beams start at their own points on the convex probe's face);
//                     lazy_eval = false, OctoMap's default, so inner nodes are kept current.
//   kRayKeysLazy      the same with lazy_eval = true and one updateInnerOccupancy() at the end
//                     of the scan: OctoMap's fastest way, its best case.
//   kInsertPointCloud per frame: insertPointCloud(the frame's echoes, origin, maxrange -1,
//                     lazy_eval = false) with the mean of the frame's ray starts as the one
//                     sensor origin it takes. It ray-casts every echo from that origin, merges
//                     the frame's free and occupied cells into key sets (a cell once per frame,
//                     occupied winning) and updates each; beams without an echo are not in the
//                     cloud (insertPointCloud has no "no echo up to here" ray).
#include <cstdint>
#include <memory>

#include "bench/scan_rays.h"

namespace echosight::bench {

enum class OctomapCarveMode { kRayKeys, kRayKeysLazy, kInsertPointCloud };

struct OctomapCarveCounts {
  std::uint64_t rays = 0;          // rays ray-cast
  std::uint64_t free_updates = 0;  // updateNode(key, false) calls
  std::uint64_t hit_updates = 0;   // updateNode(key, true) calls
};

class OctomapCarver {
 public:
  OctomapCarver(double voxel_m, OctomapCarveMode mode);
  ~OctomapCarver();
  // A fresh, empty tree (its predecessor's destruction is the caller's, untimed, business).
  void reset();
  // One frame's rays into the tree; adds to the counts. kInsertPointCloud counts nothing here
  // (insertPointCloud does not say what it updated): use count_point_cloud_frame.
  void frame(const RayFrame& f, OctomapCarveCounts* counts);
  // Ends a scan: kRayKeysLazy's updateInnerOccupancy(); nothing for the other modes.
  void finish();
  // The keys insertPointCloud updates for this frame (its own computeUpdate), without touching
  // the tree: how kInsertPointCloud's updates are counted, outside the timing.
  void count_point_cloud_frame(const RayFrame& f, OctomapCarveCounts* counts);
  std::size_t leaves() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace echosight::bench
