#pragma once
// The third-party anchors of the voxel binning bench, each in its own translation unit so the
// heavy headers (PCL, OctoMap) stay out of the others and a missing library only drops its
// anchor. Each is a Google Benchmark body binning the whole stream once per iteration and
// reporting points/s; *voxels gets the voxel count of the last iteration.
#include <benchmark/benchmark.h>

#include <cstddef>
#include <vector>

#include "pipeline/messages/point_batch_msg.h"

namespace echosight::bench {

// pcl::VoxelGrid<pcl::PointXYZI>, leaf voxel_m on every axis, filter() over the whole cloud
// (the cloud is converted to PCL's type once, outside the timing).
void bm_pcl_voxelgrid(benchmark::State& state, const std::vector<PointXYZI>* points, double voxel_m,
                      std::size_t* voxels);

// octomap::OcTree at resolution voxel_m: updateNode(point, occupied, lazy_eval = true) per
// point, then one updateInnerOccupancy() (inside the timing). Tree destruction is not timed.
void bm_octomap(benchmark::State& state, const std::vector<PointXYZI>* points, double voxel_m,
                std::size_t* voxels);

}  // namespace echosight::bench
