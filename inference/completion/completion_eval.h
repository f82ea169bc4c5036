#pragma once
// Scores completion methods on a completion test split (completion_dataset_file.h). Ground truth
// per sample: its truth views back-projected without erosion or outlier removal (the surface the
// four cameras see - all a view-based network can output). Methods: "input" (the sparse input
// itself), "mirror_symmetry" (mirror_symmetry.h) and "network" (object_completer.h). Scores
// (completion_metrics.h) in the normalised object frame, averaged over samples, overall and per
// input size.
#include <functional>
#include <map>
#include <string>
#include <vector>

#include "inference/completion/completion_dataset_file.h"
#include "inference/completion/completion_metrics.h"
#include "inference/completion/object_completer.h"

namespace echosight::completion {

struct MethodScore {
  CompletionScore mean;
  std::map<std::size_t, CompletionScore> by_input_points;
  std::size_t samples = 0;
  double mean_points = 0;   // size of the completed cloud
  double mean_seconds = 0;  // wall time of one completion (this machine, this run)
};

// A completion method: input points (normalised frame) -> completed cloud.
using CompletionMethod = std::function<std::vector<Eigen::Vector3f>(
    const CompletionSample&, const std::vector<Eigen::Vector3f>& input)>;

struct CompletionEvaluation {
  std::vector<std::pair<std::string, MethodScore>> methods;  // in the order given
  std::size_t objects = 0, samples = 0;
  double truth_points = 0;  // mean ground-truth cloud size
};

std::vector<Eigen::Vector3f> input_points(const CompletionSample& s);
std::vector<Eigen::Vector3f> truth_points(const CompletionSample& s);

CompletionEvaluation evaluate_completion(
    const std::vector<CompletionSample>& test,
    const std::vector<std::pair<std::string, CompletionMethod>>& methods,
    const std::function<void(std::size_t, std::size_t)>& progress = {});

// metrics.json: {"<method>": {"cd_l1", "cd_l2", "fscore_1pct", "precision_1pct", "recall_1pct",
// "points", "by_input_points": {"800": {...}}}, ..., "test_set": {...}} (docs/file-formats.md).
std::string write_completion_metrics(const std::string& path, const CompletionEvaluation& e,
                                     const CompletionHeader& header, const std::string& weights);

// A Fig. 6-like picture: per sample a row of the input cloud's views | (with a completer) the
// inpainted views | the completed cloud projected back | the truth views (XYZ as RGB,
// background black).
std::string write_views_png(const std::string& path, const std::vector<CompletionSample>& samples,
                            std::size_t count, int splat, ObjectCompleter* completer = nullptr);

}  // namespace echosight::completion
