// The shipped PointNet weights (inference/weights/pointnet_seg_cpu.esw, balanced, trained on
// centroid and scan clouds) scored as echosight-eval-seg scores them (inference/eval/seg_eval.h,
// the worker's test-time rotations) on the first validation centroid objects of the dataset they
// were trained on: a retrained or broken file, or a kernel or dataset change that costs accuracy,
// fails here. Validation, not test: a test run every CI run would score the test split over and
// over (the test split is scored once per shipped model, inference/weights/README.md).
#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <string>
#include <vector>

#include "inference/dataset/dataset_file.h"
#include "inference/dataset/dataset_generator.h"
#include "inference/dataset/scene.h"
#include "inference/eval/seg_eval.h"
#include "pipeline/config/config.h"

namespace {

// The shipped weights' centroid dataset (`echosight-seg-dataset --airplanes train_families
// --seed 1 --count 1000`, inference/weights/README.md; they were trained on its scans too) and
// how many of its validation objects are scored.
constexpr std::uint64_t kShippedSegDatasetSeed = 1;
constexpr std::size_t kShippedSegDatasetObjects = 1000;
constexpr const char* kShippedSegDatasetAirplanes = "train_families";
constexpr std::size_t kShippedSegValidationObjects = 12;

// The partial clouds (sliced, one-side, buried: Table 1's protocol) of the first `objects`
// validation objects of the shipped weights' dataset, in the order its val.esseg holds them. Every
// object draws from its own generator seeded by (seed, id), so generating only the first ids
// gives those very clouds; they are picked by the 1000-object split so that none of them was
// trained on.
std::vector<echosight::seg::DatasetSample> shipped_seg_validation_clouds(
    const std::filesystem::path& dir, std::size_t objects) {
  using namespace echosight::seg;
  const std::vector<std::uint8_t> split =
      split_objects(kShippedSegDatasetObjects, kShippedSegDatasetSeed);
  std::size_t last = 0;
  for (std::size_t id = 0, n = 0; id < split.size() && n < objects; ++id)
    if (split[id] == static_cast<std::uint8_t>(Split::kVal)) {
      last = id;
      ++n;
    }
  DatasetOptions o;
  o.out_dir = dir.string();
  o.seed = kShippedSegDatasetSeed;
  o.objects = last + 1;
  o.airplanes = kShippedSegDatasetAirplanes;
  const DatasetSummary s = generate_dataset(o, nullptr);
  EXPECT_TRUE(s.error.empty()) << s.error;
  std::vector<DatasetSample> out;
  for (Split f : {Split::kTrain, Split::kVal, Split::kTest}) {
    DatasetRead r = read_dataset((dir / split_file_name(f)).string());
    EXPECT_TRUE(r.error.empty()) << r.error;
    for (DatasetSample& c : r.samples)
      if (split[c.object_id] == static_cast<std::uint8_t>(Split::kVal) &&
          c.variant != static_cast<std::uint8_t>(SceneVariant::kComplete))
        out.push_back(std::move(c));
  }
  std::stable_sort(out.begin(), out.end(), [](const DatasetSample& a, const DatasetSample& b) {
    return a.object_id < b.object_id;
  });
  return out;
}

}  // namespace

TEST(ShippedSegWeights, AccuracyOnValidationPartialClouds) {
  namespace fs = std::filesystem;
  const fs::path dir = fs::temp_directory_path() / ("es_shipped_seg_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  const std::vector<echosight::seg::DatasetSample> clouds =
      shipped_seg_validation_clouds(dir, kShippedSegValidationObjects);
  fs::remove_all(dir);
  ASSERT_EQ(clouds.size(), 3 * kShippedSegValidationObjects);
  // The worker's turns (the [inference] rotations default, also echosight-eval-seg's).
  const int rotations = static_cast<int>(echosight::Config{}.inference.rotations);
  const std::string weights =
      std::string(ECHOSIGHT_SOURCE_DIR) + "/inference/weights/pointnet_seg_cpu.esw";
  const echosight::seg::SegEvaluation e =
      echosight::seg::evaluate_weights(weights, clouds, nullptr, rotations);
  ASSERT_TRUE(e.error.empty()) << e.error;
  ASSERT_EQ(e.clouds, clouds.size());
  const auto& m = e.confusion;
  std::printf("[ seg ] %zu clouds, %d rotations: class mean %.4f, overall %.4f, mIoU %.4f\n",
              e.clouds, rotations, m.class_mean(), m.overall(), m.mean_iou());
  // Measured 2026-12-25 for the weights shipped that day (centroid + scan clouds) on these 36
  // clouds (the first 36 partial clouds of the validation split; its test split's 900 give
  // README.md's 0.834 / 0.819 / 0.622): class mean 0.8482, overall 0.8258, mIoU 0.6474. The run
  // is deterministic; the floors sit 0.02-0.03 under.
  EXPECT_GE(m.class_mean(), 0.82);
  EXPECT_GE(m.overall(), 0.80);
  EXPECT_GE(m.mean_iou(), 0.62);
}
