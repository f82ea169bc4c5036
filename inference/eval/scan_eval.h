#pragma once
// Segmentation scored on a simulated scan (issue #6, "also on simulated scans"): the voxels an
// echosightd run wrote (cloud.ply), each labelled from the simulator's truth (truth_surface.ply,
// a part label per 1 mm surface sample: the label of the nearest sample within
// truth_radius_m, 'none' beyond it), segmented as the budgeted worker segments its region
// (RegionSegmenter: FPS to 1024, the dataset's normalisation, the kernel, labels carried back to
// every voxel) over the region of interest (the whole cloud when roi_min == roi_max).
#include <string>

#include "inference/eval/seg_eval.h"
#include "inference/eval/truth_labels.h"  // seg_class_of_part

namespace echosight::seg {

struct ScanEvalOptions {
  std::string scan_dir;             // holds cloud.ply and truth_surface.ply
  double truth_radius_m = 0.002;    // a voxel farther from every truth sample is 'none'
  double roi_min_m[3] = {0, 0, 0};  // base frame; min == max on every axis: the whole cloud
  double roi_max_m[3] = {0, 0, 0};
  int rotations = 1;  // test-time turns of the kernel (PointNetKernel::set_rotations)
};

struct ScanEvaluation {
  SegEvaluation seg;                    // confusion over the region's voxels; clouds = 1
  std::size_t cloud_voxels = 0;         // in cloud.ply
  std::size_t region_voxels = 0;        // inside the region of interest
  std::size_t truth_samples = 0;        // in truth_surface.ply
  std::size_t beyond_truth_radius = 0;  // region voxels labelled 'none' for want of a sample
};

// Reads both files, labels, segments and scores; errors (a missing or malformed file, an empty
// region, a bad weight file) in .seg.error, naming the file and what is wrong.
ScanEvaluation evaluate_scan(const std::string& weights_path, const ScanEvalOptions& options);

}  // namespace echosight::seg
