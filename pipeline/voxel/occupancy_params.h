#pragma once
// OccupancyParams: the evidence map's settings ([voxel.occupancy], docs/config.md). Params only:
// config/ fills them from TOML without seeing the map.
//
// Each voxel keeps a clamped log-odds of being occupied (as OctoMap does): a frame whose echoes
// land in it adds `hit`, a frame whose beams pass through it adds `miss` (at most once each per
// frame, so the evidence counts frames, not beams). Voxels at or above `threshold` are the
// output (cloud.ply / cloud.pcd, the DDS scene, the worker's input); the others stay in the map
// and may still be confirmed.
namespace echosight {

inline constexpr int kMaxGrazeRun = 16;  // the largest graze_run (voxels)

struct OccupancyParams {
  bool enabled = true;      // false: every voxel is output and nothing is carved
  float hit = 0.85f;        // log-odds per frame with an echo in the voxel (p = 0.70)
  float miss = -0.4f;       // log-odds per frame with a beam through it (p = 0.40)
  float clamp_min = -2.0f;  // log-odds bounds: a voxel can always change its mind
  float clamp_max = 3.5f;
  float threshold = 0.0f;  // output voxels at or above (p = 0.5)
  // A beam carves only up to this far before its echo: the echo's own surface (and the
  // echo's axial extent) is never carved by the beam that found it.
  double carve_margin_m = 0.003;
  // A beam counts as passing through a voxel only when it passes this close to the mean of the
  // voxel's points: a beam that cuts a voxel's corner says nothing about a surface point at the
  // far side of it (grazing surfaces, thin wires). About half the beam width.
  double carve_radius_m = 0.0005;
  // The grazing cue: a beam that passes within carve_radius_m of this many stored voxels in a
  // row (one empty cell between them allowed) runs along a surface, not through it, and carves
  // none of them. A beam crossing a surface, a particle or a fish's trail passes one or two
  // such voxels; one at a grazing angle theta to a surface passes about 1 / sin(theta). 0 = off
  // (the turbid-water profile: a particle's streak along a beam is such a row too).
  int graze_run = 2;
  // ... and only when one voxel of the row was hit this few frames ago or fewer: grazing beams
  // say nothing new about a surface that other beams see now, but a surface nobody has seen
  // for longer (an object taken away) is carved by them as by any other beam. 0 = any age.
  int graze_recent_frames = 200;
  // Longer beams are clipped to this length (and counted): a ray beyond the map's extent or a
  // broken pose never walks the whole key range.
  double max_ray_m = 0.5;
  // The spatial cue (cluster_filter.h): output voxels are published and written only when they
  // belong to a 26-connected cluster of at least this many output voxels. 1 = off.
  int min_cluster = 1;
  // The persistence cue (cluster_filter.h): a cluster is output only when at least this many of
  // its voxels are persistent, hit by frames at least persistent_frames apart (last - first
  // frame). A static surface stays in the slice for a few frames as the sweep moves on, and
  // later passes see it again; a fish or a bubble moves on, so no voxel of its trail is hit
  // twice, however large the trail. 0 = off.
  int min_persistent = 0;
  int persistent_frames = 2;
};

// What the consumers' cluster filter needs (cluster_filter.h): both cues, off when the evidence
// map is off (every voxel is output then).
struct ClusterCue {
  int min_cluster = 1;
  int min_persistent = 0;
  int persistent_frames = 2;
  bool on() const noexcept { return min_cluster > 1 || min_persistent > 0; }
};
inline ClusterCue cluster_cue(const OccupancyParams& o) noexcept {
  if (!o.enabled) return {};
  return {o.min_cluster, o.min_persistent, o.persistent_frames};
}

}  // namespace echosight
