#include "inference/completion/completion_metrics.h"

#include <cmath>
#include <limits>

#include "inference/completion/point_grid.h"

namespace echosight::completion {

float fscore_threshold(const std::vector<Eigen::Vector3f>& truth) {
  if (truth.empty()) return 0;
  Eigen::Vector3f lo = truth[0], hi = truth[0];
  for (const auto& p : truth) {
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
  }
  return 0.01f * (hi - lo).norm();
}

namespace {

struct OneWay {
  double mean = 0, mean_sq = 0, within = 0;
};

OneWay one_way(const std::vector<Eigen::Vector3f>& from, const PointGrid& to, float tau) {
  OneWay o;
  for (const auto& p : from) {
    const double d2 = to.nearest(p);
    o.mean += std::sqrt(d2);
    o.mean_sq += d2;
    o.within += d2 <= static_cast<double>(tau) * tau ? 1 : 0;
  }
  const double n = static_cast<double>(from.size());
  o.mean /= n;
  o.mean_sq /= n;
  o.within /= n;
  return o;
}

}  // namespace

CompletionScore score_completion(const std::vector<Eigen::Vector3f>& predicted,
                                 const std::vector<Eigen::Vector3f>& truth) {
  CompletionScore s;
  if (predicted.empty() || truth.empty()) {
    s.cd_l1 = s.cd_l2 = std::numeric_limits<double>::infinity();
    return s;
  }
  const float tau = fscore_threshold(truth);
  const PointGrid gt(truth), pr(predicted);
  const OneWay a = one_way(predicted, gt, tau), b = one_way(truth, pr, tau);
  s.cd_l1 = 1000.0 * (a.mean + b.mean) / 2.0;
  s.cd_l2 = 1000.0 * (a.mean_sq + b.mean_sq);
  s.precision = a.within;
  s.recall = b.within;
  s.fscore = s.precision + s.recall > 0 ? 2 * s.precision * s.recall / (s.precision + s.recall) : 0;
  return s;
}

}  // namespace echosight::completion
