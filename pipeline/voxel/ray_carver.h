#pragma once
// RayCarver: the evidence map's free-space half. Every beam of a frame is a measurement of
// empty water from where its echo search starts to its echo (or to the end of its search when
// it found none); the carver walks each beam's voxels (Amanatides & Woo's 3D DDA) and gives a
// miss to every stored voxel the beam really passed through:
//   - only up to carve_margin_m before the echo: the echo's own surface is never carved by the
//     beam that found it;
//   - only where the beam passes within carve_radius_m of the voxel's mean point, before that
//     point: a beam cutting a voxel's corner, or ending just short of a grazing surface's
//     points, says nothing about them;
//   - once per voxel per frame, and never a voxel hit in the same frame (VoxelHash::apply_miss);
//   - with graze_run > 0, not where the beam passes that many such voxels in a row, one of
//     them hit within graze_recent_frames: it runs along a surface that is being seen (a
//     freehand probe's beams graze surfaces at all angles); a surface nobody has seen lately
//     (an object taken away) is carved as before.
// A run is held in a fixed array of kMaxGrazeRun voxels until it ends.
// Voxels that were never hit are not stored: a miss on empty water changes nothing, so a beam
// costs a block-bit test per voxel it crosses (VoxelHash::block_may_hold), a hash probe only
// in 4x4x4 blocks that hold voxels, and an update only where the probe finds one.
//
// Bad input: a ray with a non-finite end never carves (counted); a ray longer than max_ray_m or
// leaving the map's key range is clipped (counted) and carves what remains.
// Contract: the map's writer thread only (the voxel hash stage); carve() allocates nothing and
// is noexcept.
#include <cstdint>

#include "pipeline/messages/point_batch_msg.h"
#include "pipeline/voxel/occupancy_params.h"
#include "pipeline/voxel/voxel_hash.h"

namespace echosight {

struct CarveCounts {
  std::uint64_t rays = 0;             // rays carved (hit or not)
  std::uint64_t rays_non_finite = 0;  // refused: a non-finite start or end
  std::uint64_t rays_clipped = 0;     // shortened to max_ray_m or to the map's key range
  std::uint64_t voxels_visited = 0;   // voxels the rays crossed (a block-bit test each, a
                                      // hash probe where the block holds voxels)
  std::uint64_t voxel_updates = 0;    // misses applied
  std::uint64_t voxels_grazed = 0;    // left uncarved by the grazing cue (graze_run)
};

class RayCarver {
 public:
  RayCarver(const OccupancyParams& params, double voxel_size_m);
  // Carves rays[0, n) of `frame` into the map; returns this call's counts (also accumulated).
  CarveCounts carve(VoxelHash* map, const BeamRay* rays, std::uint32_t n,
                    std::uint32_t frame) noexcept;
  const CarveCounts& totals() const noexcept { return totals_; }

 private:
  void carve_one(VoxelHash* map, const BeamRay& r, std::uint32_t frame, CarveCounts* c) noexcept;
  double voxel_size_, inv_voxel_;
  double margin_, radius2_, max_ray_;
  int graze_run_;
  std::uint32_t graze_recent_;
  CarveCounts totals_;
};

}  // namespace echosight
