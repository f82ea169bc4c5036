#pragma once
// Writes the voxel map as a point cloud other tools open (CloudCompare, MeshLab, Open3D, PCL):
// one point per voxel at the mean position of its points, metres, base frame.
//   PLY: binary_little_endian 1.0, vertex properties float x y z, float intensity (mean grey
//        level, 0..255 scale), uint count (points binned into the voxel), float confidence
//        (the voxel's occupancy probability, Voxel::confidence), uint label (the part label of
//        the run's last segmentation, inference/seg_classes.h; 0 none or not segmented).
//   PCD: v0.7, FIELDS x y z intensity count confidence label, SIZE 4 4 4 4 4 4 4, TYPE
//        F F F F U F U, DATA binary (label as PCL's PointXYZL: uint32).
// Both write atomically (atomic_file.h: a crash leaves the previous file whole) and throw
// std::runtime_error naming the file on I/O errors. Main thread only (they allocate). The
// header and record helpers below are what they write, for writers that must not allocate
// (the checkpoint writer).
#include <cstddef>
#include <cstdint>
#include <string>

#include "pipeline/voxel/voxel_hash.h"

namespace echosight {

#pragma pack(push, 1)
struct CloudRecord {  // one vertex of cloud.ply / cloud.pcd, 28 bytes
  float x, y, z, intensity;
  std::uint32_t count;
  float confidence;
  std::uint32_t label;
};
#pragma pack(pop)
static_assert(sizeof(CloudRecord) == 28);
CloudRecord cloud_record(const Voxel& v, std::uint8_t label) noexcept;
// The headers for n vertices into buf; their length, 0 when cap is too small.
std::size_t format_cloud_ply_header(char* buf, std::size_t cap, std::size_t n,
                                    const char* comment) noexcept;
std::size_t format_cloud_pcd_header(char* buf, std::size_t cap, std::size_t n) noexcept;

// labels: n labels, or null (all 0).
void write_cloud_ply(const std::string& path, const Voxel* voxels, std::size_t n,
                     const std::string& comment, const std::uint8_t* labels = nullptr);
void write_cloud_pcd(const std::string& path, const Voxel* voxels, std::size_t n,
                     const std::uint8_t* labels = nullptr);

}  // namespace echosight
