#include "inference/eval/scan_eval.h"

#include <stdexcept>
#include <vector>

#include "inference/kernel/pointnet_kernel.h"
#include "inference/region_segmenter.h"
#include "inference/seg_classes.h"
#include "inference/weights_file.h"
#include "pipeline/eval/ply_points.h"
#include "pipeline/eval/point_grid.h"
#include "pipeline/sim/scene_objects.h"

namespace echosight::seg {

int seg_class_of_part(int part_label) noexcept {
  if (part_label == kLabelFunnel) return static_cast<int>(SegClass::kSuperstructure);
  if (part_label < 0 || part_label >= kSegClassCount) return static_cast<int>(SegClass::kNone);
  return part_label;
}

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
  std::vector<float> xyz;
  std::vector<std::uint8_t> truth_labels;
  {
    std::vector<Eigen::Vector3d> tp;
    tp.reserve(truth.size());
    for (const TruthPoint& t : truth) tp.push_back(t.position);
    const PointGrid grid(tp, o.truth_radius_m);
    for (const TruthPoint& v : cloud) {
      bool inside = true;
      for (int a = 0; a < 3 && !whole; ++a)
        inside = inside && v.position[a] >= o.roi_min_m[a] && v.position[a] <= o.roi_max_m[a];
      if (!inside) continue;
      std::int64_t nearest = -1;
      const double d = grid.nearest(v.position, o.truth_radius_m, &nearest);
      const bool near = nearest >= 0 && d <= o.truth_radius_m;
      if (!near) ++r.beyond_truth_radius;
      truth_labels.push_back(static_cast<std::uint8_t>(
          near ? seg_class_of_part(truth[static_cast<std::size_t>(nearest)].label) : 0));
      for (int a = 0; a < 3; ++a) xyz.push_back(static_cast<float>(v.position[a]));
    }
  }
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
