#pragma once
// Evaluation of a segmentation weight file with the Eigen kernel on a test split: the metrics of
// Table 1 (per-class accuracy, class mean, overall) and per-class IoU / mIoU, as metrics.json,
// and a PNG of a few clouds (truth | prediction).
#include <string>
#include <vector>

#include "inference/dataset/dataset_file.h"
#include "inference/dataset/seg_augment.h"
#include "inference/seg_metrics.h"

namespace echosight::seg {

struct SegEvaluation {
  ConfusionMatrix confusion{8};
  std::size_t clouds = 0;
  std::string error;
};

// Runs every sample (which must have PointNetKernel::kPoints points) through the kernel, with
// `rotations` test-time turns (PointNetKernel::set_rotations).
SegEvaluation evaluate_weights(const std::string& weights_path,
                               const std::vector<DatasetSample>& samples,
                               std::vector<std::vector<std::uint8_t>>* predictions,
                               int rotations = 1);

// The scanner's faults put into test clouds (echosight-eval-seg --gap-prob, --gap-width,
// --outliers), to score a model on clouds with sweep gaps and floating echoes: each cloud is
// replaced by augment_seg_sample's draw of its own point count (the slab's points left out and
// the rest drawn again, with repeats, to the same count; then echoes), from one DatasetRng seeded
// `seed` in sample order, so every model is scored on the same faulty clouds.
struct InjectedFaults {
  std::size_t gapped_clouds = 0;  // clouds that lost a slab
  std::size_t gap_points = 0;     // cloud points inside those slabs
  std::size_t echoes = 0;         // points replaced by floating echoes
};
InjectedFaults inject_faults(std::vector<DatasetSample>& samples, const SegAugmentOptions& o,
                             std::uint64_t seed);

// metrics.json: {"schema", "weights", "test_clouds", "test_points", "classes": {name:
// {"accuracy", "iou", "points"}}, "class_mean_accuracy", "overall_accuracy", "miou"}; absent
// classes have null accuracy / IoU. extra: more members, written as given after "test_points"
// (e.g. "\"source\": \"scan\", ..."), for evaluations of another source.
std::string write_metrics_json(const std::string& path, const std::string& weights,
                               const SegEvaluation& e, const std::string& extra = "");

// A PNG of up to `count` clouds, each as truth (left) and prediction (right), oblique view,
// coloured by class, with a legend.
std::string write_cloud_png(const std::string& path, const std::vector<DatasetSample>& samples,
                            const std::vector<std::vector<std::uint8_t>>& predictions,
                            std::size_t count);

}  // namespace echosight::seg
