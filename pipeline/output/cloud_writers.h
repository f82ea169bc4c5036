#pragma once
// Writes the voxel map as a point cloud other tools open (CloudCompare, MeshLab, Open3D, PCL):
// one point per voxel at the mean position of its points, metres, base frame.
//   PLY: binary_little_endian 1.0, vertex properties float x y z, float intensity (mean grey
//        level, 0..255 scale), uint count (points binned into the voxel), float confidence
//        (the voxel's occupancy probability, Voxel::confidence), uint label (the part label of
//        the run's last segmentation, inference/seg_classes.h; 0 none or not segmented).
//   PCD: v0.7, FIELDS x y z intensity count confidence label, SIZE 4 4 4 4 4 4 4, TYPE
//        F F F F U F U, DATA binary (label as PCL's PointXYZL: uint32).
// Both throw std::runtime_error naming the file on I/O errors. Main thread only (allocates).
#include <cstddef>
#include <cstdint>
#include <string>

#include "pipeline/voxel/voxel_hash.h"

namespace echosight {

// labels: n labels, or null (all 0).
void write_cloud_ply(const std::string& path, const Voxel* voxels, std::size_t n,
                     const std::string& comment, const std::uint8_t* labels = nullptr);
void write_cloud_pcd(const std::string& path, const Voxel* voxels, std::size_t n,
                     const std::uint8_t* labels = nullptr);

}  // namespace echosight
