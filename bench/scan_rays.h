#pragma once
// The beams of a real simulated scan, frame by frame, as the voxel hash stage receives them:
// the built-in simulator's frames and poses through the daemon's own sources (make_sources,
// quick_sim_config's scan at the given frame rate), each frame through the daemon's EchoFilter
// and BackProjector with rays enabled as Pipeline enables them (every beam's search range from
// EchoFilter::beam_search_range_px), the pose interpolated between its two bracketing samples
// as the synchronizer does. For the carving bench (carve_bench.cpp): frames are kept
// consecutive, so the map is built up and carved as in a live scan, and only the points and
// rays are kept (not the images).
#include <cstdint>
#include <string>
#include <vector>

#include "pipeline/config/config.h"
#include "pipeline/messages/point_batch_msg.h"

namespace echosight::bench {

struct RayFrame {
  std::uint32_t frame_seq = 0;
  std::vector<PointXYZI> points;  // the frame's echoes, base frame (PointBatchMsg::points)
  std::vector<BeamRay> rays;      // one per searched beam (PointBatchMsg::rays)
};

struct RayScan {
  std::vector<RayFrame> frames;
  int beams = 0;
  double fps = 0;
  std::uint64_t points = 0, rays = 0, hit_rays = 0;
  std::string origin;  // where the frames came from, for the report
};

// The first max_frames frames (<= 0: all) of quick_sim_config's scan at `fps` with config's
// rig, echo filter and voxel settings. Returns an empty scan and sets *why when the simulator
// fails or delivers nothing.
RayScan simulator_scan_rays(const Config& config, double fps, int max_frames, std::string* why);

}  // namespace echosight::bench
