// Segmentation metrics and the echosight-eval-seg contract.
#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>

#include "inference/dataset/dataset_generator.h"
#include "inference/eval/seg_eval.h"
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

TEST(SegEval, InjectedFaultsKeepThePointCountRepeatBySeedAndAreCounted) {
  DatasetRng draw(5);
  std::vector<DatasetSample> clean(3);
  for (DatasetSample& s : clean)
    for (int p = 0; p < 512; ++p) {
      for (int a = 0; a < 3; ++a) s.xyz.push_back(draw.uniform(-0.5f, 0.5f));
      s.labels.push_back(static_cast<std::uint8_t>(SegClass::kBody));
    }
  std::vector<DatasetSample> same = clean;
  EXPECT_EQ(inject_faults(same, {}, 1).gap_points, 0u);  // no fault asked: clouds untouched
  for (std::size_t i = 0; i < clean.size(); ++i) EXPECT_EQ(same[i].xyz, clean[i].xyz);

  SegAugmentOptions o;
  o.gap_probability = 1;
  o.gap_width = 0.2;
  o.outlier_fraction = 0.05;
  std::vector<DatasetSample> a = clean, b = clean, c = clean;
  const InjectedFaults fa = inject_faults(a, o, 7);
  const InjectedFaults fb = inject_faults(b, o, 7);
  inject_faults(c, o, 8);
  EXPECT_EQ(fa.gapped_clouds, 3u);
  EXPECT_GT(fa.gap_points, 3u * 512 / 20);  // a 0.2 slab of a unit cube holds about a fifth
  EXPECT_LT(fa.gap_points, 3u * 512 / 2);
  EXPECT_EQ(fa.echoes, 3u * 26);  // round(0.05 * 512) per cloud
  EXPECT_EQ(fb.gap_points, fa.gap_points);
  for (std::size_t i = 0; i < clean.size(); ++i) {
    ASSERT_EQ(a[i].labels.size(), 512u);
    ASSERT_EQ(a[i].xyz.size(), 3u * 512);
    EXPECT_EQ(a[i].xyz, b[i].xyz) << "the same seed gives the same faulty clouds";
    EXPECT_NE(a[i].xyz, c[i].xyz) << "another seed gives others";
    EXPECT_EQ(std::count(a[i].labels.begin(), a[i].labels.end(),
                         static_cast<std::uint8_t>(SegClass::kNone)),
              26);
  }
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
  // With faults: the echoes are 'none', which these weights get right, and the run says what
  // it put in.
  const std::string faulty = std::string(ECHOSIGHT_EVAL_TOOL) + " --weights " +
                             (dir / "w.esw").string() + " --data " + d.out_dir + " --out " +
                             (dir / "eval-faults").string() +
                             " --gap-prob 1 --outliers 0.1 > /dev/null";
  ASSERT_EQ(std::system(faulty.c_str()), 0);
  std::ifstream fin(dir / "eval-faults" / "metrics.json");
  const std::string fjson((std::istreambuf_iterator<char>(fin)), std::istreambuf_iterator<char>());
  for (const char* key : {"\"faults\": {\"gap_probability\": 1.0", "\"outlier_fraction\": 0.1",
                          "\"gapped_clouds\": ", "\"none\": {\"accuracy\": 1.0"})
    EXPECT_NE(fjson.find(key), std::string::npos) << key << " in\n" << fjson;
  EXPECT_EQ(json.find("\"faults\""), std::string::npos) << "no faults asked, none reported";
  const std::string refused = std::string(ECHOSIGHT_EVAL_TOOL) + " --weights " +
                              (dir / "w.esw").string() + " --data " + d.out_dir + " --out " +
                              (dir / "eval3").string() + " --gap-prob 1.5 2>/dev/null";
  EXPECT_NE(std::system(refused.c_str()), 0);
  // A corrupt weight file is refused with a message.
  std::ofstream(dir / "bad.esw") << "garbage";
  const std::string bad = std::string(ECHOSIGHT_EVAL_TOOL) + " --weights " +
                          (dir / "bad.esw").string() + " --data " + d.out_dir + " --out " +
                          (dir / "eval2").string() + " 2>/dev/null";
  EXPECT_NE(std::system(bad.c_str()), 0);
  fs::remove_all(dir);
}
