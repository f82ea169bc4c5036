#include "inference/eval/seg_eval.h"

#include <cmath>
#include <fstream>
#include <opencv2/imgproc.hpp>

#include "inference/kernel/pointnet_kernel.h"
#include "inference/seg_classes.h"
#include "pipeline/imageio/opencv_io.h"

namespace echosight::seg {

SegEvaluation evaluate_weights(const std::string& weights_path,
                               const std::vector<DatasetSample>& samples,
                               std::vector<std::vector<std::uint8_t>>* predictions, int rotations) {
  SegEvaluation e;
  const WeightLoad wl = read_weight_file(weights_path);
  if (!wl.error.empty()) {
    e.error = wl.error;
    return e;
  }
  std::string error;
  auto kernel = PointNetKernel::load(wl.file, &error);
  if (!kernel) {
    e.error = weights_path + ": " + error;
    return e;
  }
  kernel->set_rotations(rotations);
  e.confusion = ConfusionMatrix(kernel->spec().classes);
  std::vector<float> logits(PointNetKernel::kPoints *
                            static_cast<std::size_t>(kernel->spec().classes));
  std::vector<std::uint8_t> labels(PointNetKernel::kPoints);
  for (const DatasetSample& s : samples) {
    if (s.labels.size() != PointNetKernel::kPoints) {
      e.error = "test cloud of object " + std::to_string(s.object_id) + " has " +
                std::to_string(s.labels.size()) + " points, the kernel takes " +
                std::to_string(PointNetKernel::kPoints);
      return e;
    }
    kernel->run(s.xyz.data(), logits.data());
    kernel->labels(logits.data(), labels.data());
    for (std::size_t p = 0; p < labels.size(); ++p) e.confusion.add(s.labels[p], labels[p]);
    if (predictions) predictions->push_back(labels);
    ++e.clouds;
  }
  return e;
}

InjectedFaults inject_faults(std::vector<DatasetSample>& samples, const SegAugmentOptions& o,
                             std::uint64_t seed) {
  InjectedFaults f;
  if (!o.active()) return f;
  DatasetRng rng(seed);
  std::vector<float> xyz;
  std::vector<std::uint8_t> labels;
  for (DatasetSample& s : samples) {
    const std::size_t n = s.labels.size();
    xyz.resize(3 * n);
    labels.resize(n);
    const SegAugmentCounts c = augment_seg_sample(s, n, o, rng, xyz.data(), labels.data());
    f.gapped_clouds += c.gap_dropped > 0;
    f.gap_points += c.gap_dropped;
    f.echoes += c.outliers;
    s.xyz.swap(xyz);
    s.labels.swap(labels);
  }
  return f;
}

std::string write_metrics_json(const std::string& path, const std::string& weights,
                               const SegEvaluation& e, const std::string& extra) {
  std::ofstream o(path);
  if (!o) return path + ": cannot create";
  const auto num = [](double v) { return v < 0 ? std::string("null") : std::to_string(v); };
  o << "{\n  \"schema\": \"echosight.seg_metrics/1\",\n  \"weights\": \"" << weights
    << "\",\n  \"test_clouds\": " << e.clouds << ",\n  \"test_points\": " << e.confusion.total()
    << ",\n";
  if (!extra.empty()) o << "  " << extra << ",\n";
  o << "  \"classes\": {\n";
  for (int c = 0; c < e.confusion.classes(); ++c)
    o << "    \"" << seg_class_name(c)
      << "\": {\"accuracy\": " << num(e.confusion.class_accuracy(c))
      << ", \"iou\": " << num(e.confusion.iou(c)) << ", \"points\": " << e.confusion.truth_count(c)
      << "}" << (c + 1 < e.confusion.classes() ? "," : "") << "\n";
  o << "  },\n  \"class_mean_accuracy\": " << e.confusion.class_mean()
    << ",\n  \"overall_accuracy\": " << e.confusion.overall()
    << ",\n  \"miou\": " << e.confusion.mean_iou()
    << ",\n  \"confusion\": {\"rows\": \"truth\", \"columns\": \"predicted\", \"counts\": [";
  for (int t = 0; t < e.confusion.classes(); ++t) {
    o << (t ? ",\n    [" : "\n    [");
    for (int p = 0; p < e.confusion.classes(); ++p) o << (p ? ", " : "") << e.confusion.at(t, p);
    o << "]";
  }
  o << "]}\n}\n";
  return o ? "" : path + ": write failed";
}

std::string write_cloud_png(const std::string& path, const std::vector<DatasetSample>& samples,
                            const std::vector<std::vector<std::uint8_t>>& predictions,
                            std::size_t count) {
  static const cv::Scalar kColours[8] = {{150, 150, 150}, {40, 40, 220}, {220, 120, 30},
                                         {40, 200, 40},   {0, 200, 230}, {180, 60, 160},
                                         {200, 200, 60},  {60, 100, 230}};
  const int tile = 320;
  count = std::min({count, samples.size(), predictions.size()});
  cv::Mat img(static_cast<int>(std::max<std::size_t>(count, 1)) * tile + 30, 2 * tile, CV_8UC3,
              cv::Scalar(255, 255, 255));
  // Oblique view: turn 30 deg about z, tilt 60 deg, orthographic.
  const float cz = std::cos(0.52f), sz = std::sin(0.52f), ct = std::cos(1.05f),
              st = std::sin(1.05f);
  for (std::size_t i = 0; i < count; ++i)
    for (int side = 0; side < 2; ++side) {
      const auto& lab = side == 0 ? samples[i].labels : predictions[i];
      for (std::size_t p = 0; p < lab.size(); ++p) {
        const float x = samples[i].xyz[3 * p], y = samples[i].xyz[3 * p + 1],
                    z = samples[i].xyz[3 * p + 2];
        const float u = cz * x - sz * y, w = sz * x + cz * y;
        const float v = ct * w + st * z;
        const cv::Point at(
            side * tile + tile / 2 + static_cast<int>(0.45f * tile * u),
            static_cast<int>(i) * tile + tile / 2 - static_cast<int>(0.45f * tile * v));
        cv::circle(img, at, 2, kColours[lab[p] % 8], cv::FILLED);
      }
      cv::putText(img, side == 0 ? "truth" : "prediction",
                  {side * tile + 8, static_cast<int>(i) * tile + 20}, cv::FONT_HERSHEY_SIMPLEX, 0.5,
                  {0, 0, 0});
    }
  for (int c = 0; c < kSegClassCount; ++c) {
    const cv::Point at(8 + c * 78, img.rows - 10);
    cv::circle(img, at, 5, kColours[c], cv::FILLED);
    cv::putText(img, std::string(seg_class_name(c)).substr(0, 8), at + cv::Point(8, 5),
                cv::FONT_HERSHEY_SIMPLEX, 0.35, {0, 0, 0});
  }
  return imageio::imwrite(path, img) ? "" : path + ": cannot write PNG";
}

}  // namespace echosight::seg
