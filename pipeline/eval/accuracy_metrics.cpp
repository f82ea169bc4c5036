#include "pipeline/eval/accuracy_metrics.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "pipeline/eval/point_grid.h"
#include "pipeline/sim/scene_objects.h"

namespace echosight {

std::string group_of_label(int label) {
  switch (label) {
    case kLabelNone:
      return "bed_walls";
    case kLabelBody:
    case kLabelWing:
    case kLabelTail:
    case kLabelEngine:
      return "airplane";
    case kLabelShip:
      return "ship";
    default:
      return "label_" + std::to_string(label);
  }
}

double quantile(std::vector<double> v, double q) {
  if (v.empty()) return 0.0;
  const std::size_t k =
      std::min(v.size() - 1,
               static_cast<std::size_t>(std::ceil(q * static_cast<double>(v.size()))) - (q > 0));
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(k), v.end());
  return v[k];
}

namespace {

// Metrics of one group from its cloud distances and its truth -> cloud distances.
AccuracyMetrics metrics_of(const std::vector<double>& acc, const std::vector<double>& comp,
                           double tau, double cap, double outlier) {
  AccuracyMetrics m;
  m.cloud_points = acc.size();
  m.truth_points = comp.size();
  double sa = 0, sc = 0;
  std::size_t pa = 0, pc = 0, po = 0;
  for (double d : acc) {
    sa += d;
    pa += d <= tau;
    po += d > outlier;
  }
  for (double d : comp) {
    sc += std::min(d, cap);
    pc += d <= tau;
  }
  m.accuracy_mean_mm = acc.empty() ? 0 : 1e3 * sa / acc.size();
  m.accuracy_p95_mm = 1e3 * quantile(acc, 0.95);
  m.accuracy_median_mm = 1e3 * quantile(acc, 0.5);
  m.precision_tau = acc.empty() ? 0 : static_cast<double>(pa) / acc.size();
  m.outliers = acc.empty() ? 0 : static_cast<double>(po) / acc.size();
  m.completeness_tau = comp.empty() ? 0 : static_cast<double>(pc) / comp.size();
  m.completeness_mean_mm = comp.empty() ? 0 : 1e3 * sc / comp.size();
  m.chamfer_l1_mm = 0.5 * (m.accuracy_mean_mm + m.completeness_mean_mm);
  const double p = m.precision_tau, r = m.completeness_tau;
  m.fscore_tau = p + r > 0 ? 2 * p * r / (p + r) : 0;
  return m;
}

}  // namespace

AccuracyReport evaluate_accuracy(const EvalCloud& cloud, const std::vector<TruthPoint>& visible,
                                 const AccuracyOptions& o) {
  if (cloud.distance_to_truth_m.size() != cloud.points.size() ||
      cloud.label.size() != cloud.points.size())
    throw std::invalid_argument("evaluate_accuracy: distances / labels do not match the points");
  AccuracyReport rep;
  const PointGrid grid(cloud.points, std::max(o.tau_m, 1e-4));
  rep.truth_to_cloud_m.resize(visible.size());
  for (std::size_t i = 0; i < visible.size(); ++i)
    rep.truth_to_cloud_m[i] = std::min(grid.nearest(visible[i].position, o.cap_m), o.cap_m);
  rep.all =
      metrics_of(cloud.distance_to_truth_m, rep.truth_to_cloud_m, o.tau_m, o.cap_m, o.outlier_m);

  std::map<std::string, std::pair<std::vector<double>, std::vector<double>>> by;
  for (std::size_t i = 0; i < cloud.points.size(); ++i)
    by[group_of_label(cloud.label[i])].first.push_back(cloud.distance_to_truth_m[i]);
  for (std::size_t i = 0; i < visible.size(); ++i)
    by[group_of_label(visible[i].label)].second.push_back(rep.truth_to_cloud_m[i]);
  for (const auto& [name, d] : by)
    rep.groups[name] = metrics_of(d.first, d.second, o.tau_m, o.cap_m, o.outlier_m);
  return rep;
}

}  // namespace echosight
