#include "inference/eval/truth_labels.h"

#include "inference/seg_classes.h"
#include "pipeline/eval/point_grid.h"
#include "pipeline/sim/scene_objects.h"

namespace echosight::seg {

int seg_class_of_part(int part_label) noexcept {
  if (part_label == kLabelFunnel) return static_cast<int>(SegClass::kSuperstructure);
  if (part_label < 0 || part_label >= kSegClassCount) return static_cast<int>(SegClass::kNone);
  return part_label;
}

std::vector<std::uint8_t> truth_labels(const std::vector<Eigen::Vector3d>& voxels,
                                       const std::vector<TruthPoint>& truth, double radius_m,
                                       std::size_t* beyond) {
  std::vector<Eigen::Vector3d> tp;
  tp.reserve(truth.size());
  for (const TruthPoint& t : truth) tp.push_back(t.position);
  const PointGrid grid(tp, radius_m);
  std::vector<std::uint8_t> labels;
  labels.reserve(voxels.size());
  std::size_t far = 0;
  for (const Eigen::Vector3d& v : voxels) {
    std::int64_t nearest = -1;
    const double d = grid.nearest(v, radius_m, &nearest);
    const bool near = nearest >= 0 && d <= radius_m;
    if (!near) ++far;
    labels.push_back(static_cast<std::uint8_t>(
        near ? seg_class_of_part(truth[static_cast<std::size_t>(nearest)].label) : 0));
  }
  if (beyond) *beyond = far;
  return labels;
}

}  // namespace echosight::seg
