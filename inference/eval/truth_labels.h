#pragma once
// A segmentation label for each voxel of a simulated scan from the simulator's truth
// (truth_surface.ply: 1 mm surface samples with a part label each): the label of the nearest
// sample within `radius_m`, 'none' beyond it. Shared by the scan evaluation (scan_eval.h) and the
// scan-path training clouds (dataset/scan_samples.h), so both label a voxel alike.
#include <Eigen/Core>
#include <cstdint>
#include <vector>

#include "pipeline/sim/scene.h"

namespace echosight::seg {

// *beyond (optional): how many voxels had no sample within the radius.
std::vector<std::uint8_t> truth_labels(const std::vector<Eigen::Vector3d>& voxels,
                                       const std::vector<TruthPoint>& truth, double radius_m,
                                       std::size_t* beyond);

// The simulator's part label as a segmentation class (the funnel is superstructure; an unknown
// label is 'none').
int seg_class_of_part(int part_label) noexcept;

}  // namespace echosight::seg
