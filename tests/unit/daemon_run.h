#pragma once
// Runs the whole pipeline in-process on a config, as echosightd does, and compares two
// reconstructed clouds voxel by voxel: the end-to-end tests of the live pose sources (CAN
// bridge, UR RTDE) check their run against the direct simulator run with these.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <map>
#include <string>
#include <thread>
#include <vector>

#include "pipeline/apps/source_factory.h"
#include "pipeline/config/config.h"
#include "pipeline/graph/pipeline.h"
#include "pipeline/sim/simulation.h"

namespace echosight::test {

// 40 % of the quick scan's grid, no tilted passes, no noise: the live sources play the clean
// trajectory, so the direct run must too.
inline SimConfig short_clean_scan() {
  SimConfig s = quick_sim_config();
  s.trajectory.pass_length_scale = 0.4;
  s.trajectory.tilt_angles_deg.clear();
  s.noise = false;
  return s;
}

struct RunOut {
  std::vector<Voxel> voxels;
  Pipeline::FrameTotals totals;
  std::string summary;
};

// `pace`: frames at the scanner's rate (needed when the poses arrive in real time).
inline RunOut run_once(const Config& cfg, bool pace) {
  Sources src = make_sources(cfg);
  Pipeline p(cfg, std::move(src.frames), std::move(src.poses), pace, false);
  p.start();
  while (!p.finished()) std::this_thread::sleep_for(std::chrono::milliseconds(20));
  if (p.pose_source().is_live()) p.request_stop();  // as echosightd does
  p.join();
  RunOut r;
  r.totals = p.frame_totals();
  r.summary = p.summary_json(0, "");
  r.voxels.resize(p.hash().size());
  p.hash().copy_to(r.voxels.data());
  return r;
}

struct CloudDiff {
  std::size_t missing = 0;        // voxels of the run that the reference does not have
  std::size_t recounted = 0;      // voxels in both whose point counts differ
  double worst_m = 0;             // largest per-axis difference of the voxel means, all voxels
  double worst_same_count_m = 0;  // the same, over voxels with equal point counts
};

inline CloudDiff compare_clouds(const RunOut& reference, const RunOut& run) {
  std::map<std::uint64_t, const Voxel*> by_key;
  for (const Voxel& v : reference.voxels) by_key[v.key] = &v;
  CloudDiff d;
  for (const Voxel& v : run.voxels) {
    auto it = by_key.find(v.key);
    if (it == by_key.end()) {
      ++d.missing;
      continue;
    }
    double e = 0;
    for (int a = 0; a < 3; ++a)
      e = std::max(e, static_cast<double>(std::fabs(v.mean[a] - it->second->mean[a])));
    d.worst_m = std::max(d.worst_m, e);
    if (v.count == it->second->count)
      d.worst_same_count_m = std::max(d.worst_same_count_m, e);
    else
      ++d.recounted;
  }
  return d;
}

}  // namespace echosight::test
