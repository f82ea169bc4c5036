#include <pcl/filters/voxel_grid.h>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>

#include "bench/voxel_anchors.h"

namespace echosight::bench {

void bm_pcl_voxelgrid(benchmark::State& state, const std::vector<PointXYZI>* points, double voxel_m,
                      std::size_t* voxels) {
  pcl::PointCloud<pcl::PointXYZI>::Ptr cloud(new pcl::PointCloud<pcl::PointXYZI>);
  cloud->resize(points->size());
  for (std::size_t i = 0; i < points->size(); ++i) {
    const PointXYZI& p = (*points)[i];
    pcl::PointXYZI& q = (*cloud)[i];
    q.x = p.x;
    q.y = p.y;
    q.z = p.z;
    q.intensity = p.intensity;
  }
  cloud->width = static_cast<std::uint32_t>(cloud->size());
  cloud->height = 1;
  cloud->is_dense = true;
  const float leaf = static_cast<float>(voxel_m);
  pcl::PointCloud<pcl::PointXYZI> out;
  for (auto _ : state) {
    pcl::VoxelGrid<pcl::PointXYZI> grid;
    grid.setInputCloud(cloud);
    grid.setLeafSize(leaf, leaf, leaf);
    grid.filter(out);
    benchmark::DoNotOptimize(out.data());
    benchmark::ClobberMemory();
  }
  *voxels = out.size();
  state.SetItemsProcessed(static_cast<std::int64_t>(state.iterations() * points->size()));
}

}  // namespace echosight::bench
