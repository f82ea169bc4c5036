#include "pipeline/apps/run_outputs.h"

#include <fstream>
#include <memory>
#include <stdexcept>

#include "pipeline/graph/pipeline.h"
#include "pipeline/messages/segmentation_msg.h"
#include "pipeline/output/cloud_writers.h"
#include "pipeline/output/map_checkpoint.h"
#include "pipeline/voxel/voxel_labels.h"

namespace echosight {

std::size_t write_run_outputs(const Pipeline& p, const std::string& dir, double wall_s,
                              const std::string& config_path, const SegmentationMsg* seg) {
  const std::vector<Voxel> v = p.output_voxels();
  const std::size_t n = v.size();
  std::vector<std::uint8_t> labels(n, 0);
  if (seg && seg->keys) {
    VoxelLabels by_key(seg->count);
    by_key.assign(seg->keys, seg->labels, seg->count);
    for (std::size_t i = 0; i < n; ++i) labels[i] = by_key.label_of(v[i].key);
  }
  write_cloud_ply(
      dir + "/cloud.ply", v.data(), n,
      "echosight evidence map: metres, base frame; intensity = mean grey level; count = "
      "points per voxel; confidence = occupancy probability (output voxels only); label = part "
      "label of the last segmentation (0 none)",
      labels.data());
  write_cloud_pcd(dir + "/cloud.pcd", v.data(), n, labels.data());
  // The whole map, as the checkpoints write it: --resume goes on from a finished run too.
  if (p.config().output.checkpoint_s > 0) write_map_checkpoint(dir + "/map.ply", p.hash());
  std::ofstream s(dir + "/summary.json");
  s << p.summary_json(wall_s, config_path);
  if (!s) throw std::runtime_error(dir + "/summary.json: write failed");
  return n;
}

}  // namespace echosight

#include "pipeline/sim/truth.h"

namespace echosight {

void write_sim_truth(const Simulation& sim, const std::string& dir, std::uint64_t frames_played) {
  write_truth_ply(
      dir + "/truth_surface.ply", sim.scene().sample_surface(1e-3),
      "truth_surface: the simulated scene's surfaces sampled every 1 mm, label per part");
  // The rendering beams' density would over-sample; the pipeline's default beam count is what
  // a reconstruction can reach.
  // Only the frames that were played: a run stopped early saw less.
  VisibleSurfaceOptions o;
  o.fps = sim.config().fps;
  o.frames = frames_played;
  o.depth_scale =
      sim.config().render.scanner_speed_of_sound_mps / sim.config().render.speed_of_sound_mps;
  write_truth_ply(
      dir + "/truth_visible.ply",
      frames_played ? visible_surface(sim.scene(), sim.trajectory(), sim.rig(), 256, o)
                    : std::vector<TruthPoint>{},
      "truth_visible: noise-free first hits of every beam of every played frame, 1 mm grid");
  // Which frames the capture lost, duplicated or tore (docs/file-formats.md "truth_frames.json").
  std::ofstream f(dir + "/truth_frames.json");
  f << "{\n  \"frames\": " << sim.frame_count() << ",\n  \"dropped\": " << sim.frames_dropped()
    << ",\n  \"duplicated\": " << sim.frames_duplicated() << ",\n  \"torn\": " << sim.frames_torn()
    << ",\n  \"duplicated_frames\": [";
  const char* sep = "";
  for (std::uint64_t k = 0; k < sim.frame_count(); ++k)
    if (sim.frame_duplicated(k)) {
      f << sep << k;
      sep = ", ";
    }
  f << "],\n  \"torn_frames\": [";
  sep = "";
  for (std::uint64_t k = 0; k < sim.frame_count(); ++k)
    if (const int row = sim.frame_tear_row(k); row > 0) {
      f << sep << "{\"frame\": " << k << ", \"row\": " << row << "}";
      sep = ", ";
    }
  f << "]\n}\n";
  if (!f) throw std::runtime_error(dir + "/truth_frames.json: write failed");
}

}  // namespace echosight
