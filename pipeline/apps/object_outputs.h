#pragma once
// The object of interest a run leaves in --out DIR (formats in docs/file-formats.md), from the
// run's last segmentation and completion (LatestResults):
//   object.ply            the cut-out object: its points (voxel means) with their part labels
//   object_completed.ply  the completed object: each point marked measured or inferred
//   objects.json          per object its class, part counts, bounding box, when it was first
//                         detected and last completed, and on simulator runs its completion
//                         error against the simulator's truth (CD-L1, F-score at 1 %)
// Written only when inference ran; object_completed.ply only when a completion was published.
// Main thread, after the pipeline has been joined; throws std::runtime_error naming the file.
#include <string>

#include "pipeline/messages/latest_results.h"
#include "pipeline/runtime/clock.h"

namespace echosight {

class Simulation;

struct ObjectOutputOptions {
  TimeNs t_start_ns = 0;            // the run's start, for the times in seconds
  const Simulation* sim = nullptr;  // simulator runs: score the completion against the truth
  double truth_spacing_m = 1e-3;    // the truth surface's sampling (as truth_surface.ply)
};

// Returns objects.json's text (also written to dir/objects.json).
std::string write_object_outputs(const LatestResults& results, const std::string& dir,
                                 const ObjectOutputOptions& options);

}  // namespace echosight
