#include "inference/eval/scan_eval.h"

#include <stdexcept>
#include <vector>

#include "inference/eval/truth_labels.h"
#include "inference/kernel/pointnet_kernel.h"
#include "inference/region_segmenter.h"
#include "inference/seg_classes.h"
#include "inference/weights_file.h"
#include "pipeline/eval/ply_points.h"

namespace echosight::seg {

ScanEvaluation evaluate_scan(const std::string& weights_path, const ScanEvalOptions& o) {
  ScanEvaluation r;
  std::vector<TruthPoint> cloud, truth;
  try {
    cloud = read_ply_points(o.scan_dir + "/cloud.ply");
    truth = read_ply_points(o.scan_dir + "/truth_surface.ply");
  } catch (const std::exception& e) {
    r.seg.error = e.what();
    return r;
  }
  r.cloud_voxels = cloud.size();
  r.truth_samples = truth.size();
  if (truth.empty()) {
    r.seg.error = o.scan_dir + "/truth_surface.ply: no points (not a simulated run?)";
    return r;
  }
  const bool whole = o.roi_min_m[0] == o.roi_max_m[0] && o.roi_min_m[1] == o.roi_max_m[1] &&
                     o.roi_min_m[2] == o.roi_max_m[2];
  std::vector<Eigen::Vector3d> region;
  for (const TruthPoint& v : cloud) {
    bool inside = true;
    for (int a = 0; a < 3 && !whole; ++a)
      inside = inside && v.position[a] >= o.roi_min_m[a] && v.position[a] <= o.roi_max_m[a];
    if (inside) region.push_back(v.position);
  }
  const std::vector<std::uint8_t> truth_labels =
      seg::truth_labels(region, truth, o.truth_radius_m, &r.beyond_truth_radius);
  std::vector<float> xyz;
  xyz.reserve(3 * region.size());
  for (const Eigen::Vector3d& v : region)
    for (int a = 0; a < 3; ++a) xyz.push_back(static_cast<float>(v[a]));
  r.region_voxels = truth_labels.size();
  if (truth_labels.empty()) {
    r.seg.error = o.scan_dir + "/cloud.ply: no voxel inside the region of interest";
    return r;
  }
  const WeightLoad wl = read_weight_file(weights_path);
  if (!wl.error.empty()) {
    r.seg.error = wl.error;
    return r;
  }
  std::string error;
  auto kernel = PointNetKernel::load(wl.file, &error);
  if (!kernel) {
    r.seg.error = weights_path + ": " + error;
    return r;
  }
  r.seg.confusion = ConfusionMatrix(kernel->spec().classes);
  kernel->set_rotations(o.rotations);
  RegionSegmenter segmenter(std::move(kernel), truth_labels.size());
  std::vector<std::uint8_t> predicted(truth_labels.size());
  if (!segmenter.segment(xyz.data(), truth_labels.size(), predicted.data())) {
    r.seg.error = "segmentation of " + std::to_string(truth_labels.size()) + " voxels failed";
    return r;
  }
  for (std::size_t i = 0; i < predicted.size(); ++i)
    r.seg.confusion.add(truth_labels[i], predicted[i]);
  r.seg.clouds = 1;
  return r;
}

}  // namespace echosight::seg
