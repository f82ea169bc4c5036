#pragma once
// Files a finished run leaves in --out DIR (formats in docs/file-formats.md):
//   cloud.ply, cloud.pcd   the voxel map (one point per voxel), labelled by the last segmentation
//   map.ply                every stored voxel with its evidence (with checkpoints on), for --resume
//   summary.json           counters, drops by reason, latencies, threads
//   truth_surface.ply, truth_visible.ply   simulator runs only: the ground truth
#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>

namespace echosight {

class Pipeline;
class Simulation;
struct SegmentationMsg;

// Returns the number of voxels written to cloud.ply / cloud.pcd. seg: the run's last
// segmentation (null without inference: every label 0), whose labels go to the voxels by key.
std::size_t write_run_outputs(const Pipeline& p, const std::string& dir, double wall_s,
                              const std::string& config_path, const SegmentationMsg* seg = nullptr);
// frames_played: frames the grabber read (a run stopped early saw only those).
void write_sim_truth(const Simulation& sim, const std::string& dir, std::uint64_t frames_played);

}  // namespace echosight
