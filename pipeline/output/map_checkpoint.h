#pragma once
// map.ply: the whole evidence map as a checkpoint (every stored voxel, output or not, with all
// it needs to go on: `echosightd --resume DIR`). A binary little-endian PLY other tools open as
// a point cloud (x y z are the voxel means), whose vertex record is this MapRecord:
//   int ix iy iz (the voxel's grid index: floor(position / voxel size)), float x y z (mean,
//   metres, base frame), float intensity_sum intensity_max, uint count first_frame last_frame,
//   float log_odds, uint last_miss_frame; 52 bytes.
// The header's `comment voxel_size_m S` gives the grid (a resumed map must use the same).
// Formats: docs/file-formats.md.
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "pipeline/voxel/voxel_hash.h"

namespace echosight {

#pragma pack(push, 1)
struct MapRecord {
  std::int32_t ix, iy, iz;
  float x, y, z, intensity_sum, intensity_max;
  std::uint32_t count, first_frame, last_frame;
  float log_odds;
  std::uint32_t last_miss_frame;
};
#pragma pack(pop)
static_assert(sizeof(MapRecord) == 52);

MapRecord map_record(const Voxel& v) noexcept;
// The header for n records into buf; its length, 0 when cap is too small.
std::size_t format_map_ply_header(char* buf, std::size_t cap, std::size_t n,
                                  double voxel_size_m) noexcept;

struct MapCheckpoint {
  double voxel_size_m = 0;
  std::vector<Voxel> voxels;
  std::uint32_t last_frame = 0;  // the largest frame number in it (a resumed run goes on after)
};
// Reads a map.ply; throws std::runtime_error naming the file and what is wrong (not a map.ply,
// another layout, truncated, a grid index out of range, a non-finite value).
MapCheckpoint read_map_checkpoint(const std::string& path);
// Writes every stored voxel of map to path atomically (a finished run's map.ply); throws
// std::runtime_error naming the file. Main thread (allocates).
void write_map_checkpoint(const std::string& path, const VoxelHash& map);

}  // namespace echosight
