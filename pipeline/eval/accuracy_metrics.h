#pragma once
// Reconstruction accuracy against the simulator's ground truth (docs/accuracy.md):
//  - accuracy: distance from each reconstructed point to the true surface (the caller gives it,
//    exact, e.g. Scene::distance), mean and 95th percentile;
//  - completeness at tau: share of the visible true surface samples (truth_visible.ply: what the
//    sweep could see) that have a reconstructed point within tau;
//  - precision at tau: share of reconstructed points within tau of the true surface;
//  - F-score at tau: 2 P R / (P + R) (Knapitsch et al., Tanks and Temples 2017);
//  - Chamfer-L1: mean of (accuracy mean, mean distance visible truth -> cloud), the truth -> cloud
//    distances capped at `cap_m` (a hole costs at most that) (as the DTU / Occupancy Networks
//    evaluations);
//  - outliers: share of reconstructed points more than `outlier_m` (5 mm) from the true surface
//    (what floats in the water and was kept: issue 22).
// Per label group too: a cloud point belongs to the label of the true surface nearest to it, a
// truth sample to its own label; group completeness uses distances to the whole cloud.
//
// Contract: plain functions for tools and tests; they allocate and run on the calling thread.
#include <Eigen/Core>
#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "pipeline/sim/scene.h"

namespace echosight {

struct EvalCloud {
  std::vector<Eigen::Vector3d> points;      // base frame, metres
  std::vector<double> distance_to_truth_m;  // per point, >= 0
  std::vector<int> label;                   // per point: label of the nearest true surface
};

struct AccuracyMetrics {
  std::uint64_t cloud_points = 0, truth_points = 0;
  double accuracy_mean_mm = 0, accuracy_p95_mm = 0, accuracy_median_mm = 0;
  double precision_tau = 0;         // share of cloud points within tau
  double completeness_tau = 0;      // share of visible truth within tau of the cloud
  double completeness_mean_mm = 0;  // mean truth -> cloud distance (capped)
  double chamfer_l1_mm = 0;
  double fscore_tau = 0;
  double outliers = 0;  // share of cloud points more than outlier_m from the true surface
};

struct AccuracyOptions {
  double tau_m = 2e-3;
  double cap_m = 10e-3;     // truth -> cloud distances are capped here (holes)
  double outlier_m = 5e-3;  // a cloud point farther than this from the surface is an outlier
};

struct AccuracyReport {
  AccuracyMetrics all;
  std::map<std::string, AccuracyMetrics> groups;  // by group name (see group_of_label)
  std::vector<double> truth_to_cloud_m;           // per visible truth point (capped)
};

// The group a part label belongs to: the objects (airplane parts -> "airplane", the ship ->
// "ship"), bed and walls -> "bed_walls"; unknown labels -> "label_N".
std::string group_of_label(int label);

AccuracyReport evaluate_accuracy(const EvalCloud& cloud, const std::vector<TruthPoint>& visible,
                                 const AccuracyOptions& options = {});

// The value at quantile q (0..1) of v (nearest-rank on a sorted copy); 0 for an empty v.
double quantile(std::vector<double> v, double q);

}  // namespace echosight
