// Segmentation metrics and the echosight-eval-seg contract.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>

#include "inference/dataset/dataset_generator.h"
#include "inference/pointnet_spec.h"
#include "inference/seg_classes.h"
#include "inference/seg_metrics.h"
#include "inference/weights_file.h"

using namespace echosight::seg;
namespace fs = std::filesystem;

TEST(SegMetrics, AccuracyIouClassMeanOverall) {
  ConfusionMatrix m(3);
  // class 0: 3 points, 2 right, 1 called 1; class 1: 1 point, right; class 2 absent.
  m.add(0, 0);
  m.add(0, 0);
  m.add(0, 1);
  m.add(1, 1);
  EXPECT_DOUBLE_EQ(m.class_accuracy(0), 2.0 / 3);
  EXPECT_DOUBLE_EQ(m.class_accuracy(1), 1.0);
  EXPECT_EQ(m.class_accuracy(2), -1.0);
  EXPECT_DOUBLE_EQ(m.iou(0), 2.0 / 3);  // 2 / (3 truth + 0 false positives)
  EXPECT_DOUBLE_EQ(m.iou(1), 0.5);      // 1 / (1 truth + 1 false positive)
  EXPECT_DOUBLE_EQ(m.class_mean(), (2.0 / 3 + 1.0) / 2);
  EXPECT_DOUBLE_EQ(m.overall(), 0.75);
  EXPECT_DOUBLE_EQ(m.mean_iou(), (2.0 / 3 + 0.5) / 2);
}

TEST(EvalTool, WritesMetricsAndPicture) {
  const fs::path dir = fs::temp_directory_path() / ("echosight_eval_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  DatasetOptions d;
  d.out_dir = (dir / "data").string();
  d.objects = 4;
  ASSERT_EQ(generate_dataset(d, nullptr).error, "");
  // Weights that label everything 'none': head.out bias favours class 0.
  PointNetSpec spec = PointNetSpec::cpu(kSegClassCount);
  WeightFile w;
  w.architecture = spec.architecture();
  for (const DenseLayer& l : spec.layers()) {
    w.tensors.push_back(
        {l.name + ".weight", {l.out, l.in}, std::vector<float>(std::size_t(l.out * l.in), 0.0f)});
    std::vector<float> b(std::size_t(l.out), 0.0f);
    if (l.name == "head.out") b[0] = 1.0f;
    w.tensors.push_back({l.name + ".bias", {l.out}, b});
    if (l.batch_norm_relu)
      for (const char* s : {".bn.weight", ".bn.bias", ".bn.running_mean", ".bn.running_var"})
        w.tensors.push_back({l.name + s, {l.out}, std::vector<float>(std::size_t(l.out), 1.0f)});
  }
  ASSERT_EQ(write_weight_file((dir / "w.esw").string(), w), "");
  const std::string cmd = std::string(ECHOSIGHT_EVAL_TOOL) + " --weights " +
                          (dir / "w.esw").string() + " --data " + d.out_dir + " --out " +
                          (dir / "eval").string() + " > /dev/null";
  ASSERT_EQ(std::system(cmd.c_str()), 0);
  std::ifstream in(dir / "eval" / "metrics.json");
  const std::string json((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  for (const char* key :
       {"\"test_clouds\": ", "\"class_mean_accuracy\"", "\"overall_accuracy\"", "\"miou\"",
        "\"none\": {\"accuracy\": 1.0", "\"wing\": {\"accuracy\": 0.0"})
    EXPECT_NE(json.find(key), std::string::npos) << key << " in\n" << json;
  EXPECT_GT(fs::file_size(dir / "eval" / "clouds.png"), 1000u);
  // A corrupt weight file is refused with a message.
  std::ofstream(dir / "bad.esw") << "garbage";
  const std::string bad = std::string(ECHOSIGHT_EVAL_TOOL) + " --weights " +
                          (dir / "bad.esw").string() + " --data " + d.out_dir + " --out " +
                          (dir / "eval2").string() + " 2>/dev/null";
  EXPECT_NE(std::system(bad.c_str()), 0);
  fs::remove_all(dir);
}
