#pragma once
// The segmentation worker's settings ([inference] in the config, docs/config.md), owned here and
// filled by config/ from TOML: the worker, the completion it runs and the DDS output size their
// buffers from it as it is, with no copy into another struct. Params-only: no code, includes
// beyond the standard library and other params headers (cmake/layers.txt, layer params).
#include <string>

#include "pipeline/voxel/occupancy_params.h"

namespace echosight::seg {

// Completion of the cut-out object (issue #7; docs/completion.md), after segmentation.
struct CompletionParams {
  bool enabled = true;                // on with segmentation (off when inference.enabled is off)
  std::string weights;                // generator .esw; relative to the config; "": the shipped
  double budget_s = 0.5;              // a longer completion is a miss: counted, not published
  long long min_points = 64;          // a smaller object is not completed
  long long max_input_points = 2500;  // an even stride down to this (trained on 800, 2500)
  long long erosion = 1;              // mask erosion passes of the inpainted views
  long long sor_k = 8;                // statistical outlier removal neighbours (0: off)
  double sor_sigma = 2.0;             // ... and its threshold in standard deviations
  bool on_ray = true;                 // a pixel's point on its camera ray at the predicted depth
  bool view_consistency = true;       // points inside the 4 silhouettes' visual hull
  bool keep_input = true;             // the measured points join the completed cloud
  bool symmetry = true;               // confirmed reflections; network points only in the gaps
  double symmetry_gap = 0.1;          // ... farther than this (object frame, diagonal 1)
};

struct SegmentationWorkerParams {
  using Completion = CompletionParams;
  bool enabled = true;              // the paper's pipeline: the default run labels and completes
  std::string weights;              // .esw file, relative to the config; "": the shipped one
  double cycle_period_s = 0.5;      // one segmentation cycle started per period
  double budget_s = 0.25;           // a cycle longer than this is a miss: counted, not published
  double roi_min_m[3] = {0, 0, 0};  // region of interest, base frame; min == max on any axis:
  double roi_max_m[3] = {0, 0, 0};  // no ROI (the whole map)
  long long max_region_points = 100000;  // a larger region is taken at an even stride (counted)
  long long min_region_points = 64;      // fewer: the cycle is skipped (counted)
  long long rotations = 4;  // test-time turns about z averaged per cycle (kernel work x this)
  CompletionParams completion;
  // Not an [inference] key: the application sets it from voxel.occupancy (min_cluster,
  // min_persistent), so the worker labels what the glasses see (cluster_filter.h; the default:
  // every output voxel).
  ClusterCue clusters;
};

}  // namespace echosight::seg
