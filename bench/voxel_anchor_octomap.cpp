#include <octomap/OcTree.h>

#include <memory>

#include "bench/voxel_anchors.h"

namespace echosight::bench {

void bm_octomap(benchmark::State& state, const std::vector<PointXYZI>* points, double voxel_m,
                std::size_t* voxels) {
  std::unique_ptr<octomap::OcTree> tree;
  for (auto _ : state) {
    state.PauseTiming();
    tree.reset();  // freeing the previous iteration's tree is not binning work
    tree = std::make_unique<octomap::OcTree>(voxel_m);
    state.ResumeTiming();
    for (const PointXYZI& p : *points) tree->updateNode(p.x, p.y, p.z, true, /*lazy_eval=*/true);
    tree->updateInnerOccupancy();
    benchmark::ClobberMemory();
  }
  *voxels = tree ? tree->getNumLeafNodes() : 0;  // after the timed loop: not timed
  state.SetItemsProcessed(static_cast<std::int64_t>(state.iterations() * points->size()));
}

}  // namespace echosight::bench
