#include <octomap/OcTree.h>

#include "bench/carve_anchors.h"

namespace echosight::bench {

struct OctomapCarver::Impl {
  double voxel_m;
  OctomapCarveMode mode;
  std::unique_ptr<octomap::OcTree> tree;
  octomap::KeyRay ray;        // reused: computeRayKeys fills it in place
  octomap::Pointcloud cloud;  // reused: clear() keeps its capacity
  octomap::KeySet free_cells, occupied_cells;
};

namespace {

octomap::point3d octomap_point(const float* p) { return octomap::point3d(p[0], p[1], p[2]); }

// The one sensor origin insertPointCloud takes: the mean start of the frame's beams, on the
// probe's face (between the apex and the face of the convex array).
octomap::point3d mean_start(const RayFrame& f) {
  double s[3] = {0, 0, 0};
  for (const BeamRay& r : f.rays)
    for (int a = 0; a < 3; ++a) s[a] += r.start[a];
  const double n = f.rays.empty() ? 1.0 : static_cast<double>(f.rays.size());
  return octomap::point3d(static_cast<float>(s[0] / n), static_cast<float>(s[1] / n),
                          static_cast<float>(s[2] / n));
}

void fill_cloud(const RayFrame& f, octomap::Pointcloud* cloud) {
  cloud->clear();
  for (const BeamRay& r : f.rays)
    if (r.hit) cloud->push_back(r.end[0], r.end[1], r.end[2]);
}

}  // namespace

OctomapCarver::OctomapCarver(double voxel_m, OctomapCarveMode mode)
    : impl_(std::make_unique<Impl>()) {
  impl_->voxel_m = voxel_m;
  impl_->mode = mode;
  impl_->cloud.reserve(kMaxBeams);
  reset();
}

OctomapCarver::~OctomapCarver() = default;

void OctomapCarver::reset() {
  impl_->tree.reset();
  impl_->tree = std::make_unique<octomap::OcTree>(impl_->voxel_m);
}

void OctomapCarver::frame(const RayFrame& f, OctomapCarveCounts* counts) {
  octomap::OcTree& tree = *impl_->tree;
  if (impl_->mode == OctomapCarveMode::kInsertPointCloud) {
    fill_cloud(f, &impl_->cloud);
    tree.insertPointCloud(impl_->cloud, mean_start(f), -1.0, /*lazy_eval=*/false);
    counts->rays += impl_->cloud.size();
    return;
  }
  const bool lazy = impl_->mode == OctomapCarveMode::kRayKeysLazy;
  for (const BeamRay& r : f.rays) {
    const octomap::point3d s = octomap_point(r.start), e = octomap_point(r.end);
    if (!tree.computeRayKeys(s, e, impl_->ray)) continue;
    ++counts->rays;
    for (const octomap::OcTreeKey& k : impl_->ray) tree.updateNode(k, false, lazy);
    counts->free_updates += impl_->ray.size();
    if (r.hit) {
      tree.updateNode(e, true, lazy);
      ++counts->hit_updates;
    }
  }
}

void OctomapCarver::finish() {
  if (impl_->mode == OctomapCarveMode::kRayKeysLazy) impl_->tree->updateInnerOccupancy();
}

void OctomapCarver::count_point_cloud_frame(const RayFrame& f, OctomapCarveCounts* counts) {
  fill_cloud(f, &impl_->cloud);
  impl_->free_cells.clear();
  impl_->occupied_cells.clear();
  impl_->tree->computeUpdate(impl_->cloud, mean_start(f), impl_->free_cells, impl_->occupied_cells,
                             -1.0);
  counts->rays += impl_->cloud.size();
  counts->free_updates += impl_->free_cells.size();
  counts->hit_updates += impl_->occupied_cells.size();
}

std::size_t OctomapCarver::leaves() const { return impl_->tree->getNumLeafNodes(); }

}  // namespace echosight::bench
