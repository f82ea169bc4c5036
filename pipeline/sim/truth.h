#pragma once
// Ground truth of a simulated scan, for the accuracy tests and the daemon's truth_*.ply files.
//  - Scene::sample_surface (scene.h): the whole union surface.
//  - visible_surface: what the sweep can see: the noise-free first hit along every beam of every
//    frame (true poses, central ray of the slice, range limited to the fan's radius_start ..
//    radius_stop), deduplicated on a grid (first point per cell kept).
//  - write_truth_ply: binary little-endian PLY, float x y z (metres, base frame), uchar label.
//
// Contract: plain functions for start-up / tests: they allocate, run on the calling thread, and
// throw std::runtime_error (writer: names the path) or std::invalid_argument.
#include <cstdint>
#include <string>
#include <vector>

#include "pipeline/sim/scene.h"
#include "pipeline/sim/simulation.h"
#include "pipeline/sim/trajectory.h"

namespace echosight {

struct VisibleSurfaceOptions {
  double fps = 30.0;         // frame k at round(k * 1e9 / fps) ns, as SimFrameSource
  std::uint64_t frames = 0;  // 0: every frame of the trajectory (floor(duration * fps) + 1)
  double grid_m = 1e-3;      // deduplication grid
  double depth_scale = 1.0;  // scanner / water speed of sound (image depth stretch)
};

std::vector<TruthPoint> visible_surface(const Scene& scene, const Trajectory& trajectory,
                                        const Rig& rig, int beams,
                                        const VisibleSurfaceOptions& options = {});
// The same for a Simulation, with its fps and speeds of sound.
std::vector<TruthPoint> visible_surface(const Simulation& sim, int beams, double grid_m = 1e-3);

// `what` goes into the header's comment line (e.g. "truth_visible: first hits of the sweep").
void write_truth_ply(const std::string& path, const std::vector<TruthPoint>& points,
                     const std::string& what);

}  // namespace echosight
