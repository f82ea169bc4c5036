// The shipped completion generator (inference/weights/mvpcc_cpu.esw) through the kernel's load
// path and the worker's completer, scored as echosight-eval-completion scores it on the first
// validation objects of the dataset it was trained on: a retrained or broken file, or a change
// to the kernel, the back-projection or the symmetry fusion that costs accuracy, fails here.
// Validation, not test: a test run every CI run would score the test split over and over (the
// test split is scored once per shipped model, inference/weights/README.md).
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <memory>
#include <string>
#include <vector>

#include "inference/completion/completion_dataset.h"
#include "inference/completion/completion_eval.h"
#include "inference/completion/mirror_symmetry.h"
#include "inference/completion/mvpcc_kernel.h"
#include "inference/completion/object_completer.h"
#include "inference/dataset/dataset_file.h"
#include "inference/dataset/dataset_generator.h"
#include "inference/weights_file.h"

namespace echosight::completion {

namespace {

std::string shipped_completion_source_dir() { return ECHOSIGHT_SOURCE_DIR; }

// The first validation samples of the shipped weights' dataset (`echosight-completion-dataset
// --seed 1 --count 1000`, inference/weights/README.md): its validation split's first `objects`
// objects, each at every input size, drawn by the generator's own per-object steps so that they
// are those very samples, not objects the network was trained on.
std::vector<CompletionSample> shipped_completion_validation(std::size_t objects) {
  CompletionDatasetOptions opt;
  opt.seed = 1;
  opt.objects = 1000;
  const std::vector<std::uint8_t> split = seg::split_objects(opt.objects, opt.seed);
  const ViewRig rig(opt.image_size, opt.image_size, opt.camera_distance);
  std::vector<CompletionSample> out;
  for (std::size_t id = 0; id < opt.objects && objects > 0; ++id) {
    if (split[id] != static_cast<std::uint8_t>(seg::Split::kVal)) continue;
    --objects;
    seg::DatasetRng rng(completion_object_seed(opt.seed, id));
    std::uint8_t family = 0;
    const seg::LabelledMesh mesh = dataset_object(opt, id, rng, &family);
    for (std::size_t n : opt.input_sizes) {
      PairResult p = make_training_pair(mesh, n, rig, opt.pair, rng);
      EXPECT_TRUE(p.error.empty()) << "object " << id << ": " << p.error;
      CompletionSample s;
      s.object_id = static_cast<std::uint32_t>(id);
      s.family = family;
      for (const Eigen::Vector3f& q : p.pair.input)
        s.input.insert(s.input.end(), {q.x(), q.y(), q.z()});
      for (int a = 0; a < 3; ++a) s.centre[a] = p.pair.centre[a];
      s.scale = p.pair.scale;
      s.truth = std::move(p.pair.truth);
      out.push_back(std::move(s));
    }
  }
  return out;
}

}  // namespace

TEST(ShippedCompletionWeights, LoadAndBeatTheBaselinesOnValidationSamples) {
  const std::string path = shipped_completion_source_dir() + "/inference/weights/mvpcc_cpu.esw";
  const seg::WeightLoad w = seg::read_weight_file(path);
  ASSERT_TRUE(w.error.empty()) << w.error;
  std::string error;
  std::unique_ptr<MvpccKernel> kernel = MvpccKernel::load(w.file, &error);
  ASSERT_TRUE(kernel) << path << ": " << error;
  EXPECT_EQ(kernel->spec().architecture(), "mvpcc_v1 size=128 base=16 depth=4 views=4");

  // The sanitizer builds, where the kernel runs about 10x slower, score 2 objects: the load
  // path and the completer run, the figures are held in the plain build.
  const std::size_t objects = ECHOSIGHT_SANITIZER_RUN ? 2 : 12;
  const std::vector<CompletionSample> samples = shipped_completion_validation(objects);
  ASSERT_EQ(samples.size(), 2 * objects);
  // The evaluation tool's methods with its defaults (the worker's): 2500 input points at most,
  // the default back-projection and symmetry fusion.
  ObjectCompleter completer(std::move(kernel), 2500);
  const CompletionEvaluation e = evaluate_completion(
      samples,
      {{"input",
        [](const CompletionSample&, const std::vector<Eigen::Vector3f>& in) { return in; }},
       {"mirror_symmetry",
        [](const CompletionSample&, const std::vector<Eigen::Vector3f>& in) {
          return mirror_complete(in);
        }},
       {"network", [&completer](const CompletionSample&, const std::vector<Eigen::Vector3f>& in) {
          const std::size_t n = completer.complete_normalised(in.data(), in.size());
          return std::vector<Eigen::Vector3f>(completer.points(), completer.points() + n);
        }}});
  ASSERT_EQ(e.methods.size(), 3u);
  for (const auto& [name, m] : e.methods)
    std::printf("[ completion ] %-16s CD-L1 %.2f  CD-L2 %.2f  F@1%% %.4f  points %.0f\n",
                name.c_str(), m.mean.cd_l1, m.mean.cd_l2, m.mean.fscore, m.mean_points);
  const CompletionScore& input = e.methods[0].second.mean;
  const CompletionScore& mirror = e.methods[1].second.mean;
  const CompletionScore& net = e.methods[2].second.mean;
  // Measured 2026-12-23 on these 24 samples (the validation split's first 12 objects, each at
  // both input sizes): input 53.3 / 0.494, mirror 52.2 / 0.525, network 31.8 / 0.533 (CD-L1
  // x1000 / F-score at 1 %). The run is deterministic, so the bounds sit just beyond those.
  if (ECHOSIGHT_SANITIZER_RUN) return;
  EXPECT_LT(net.cd_l1, 33.0);
  EXPECT_GT(net.fscore, 0.52);
  EXPECT_LT(net.cd_l1, 0.75 * std::min(input.cd_l1, mirror.cd_l1));
  EXPECT_GT(net.fscore, input.fscore + 0.02);
  // Not asserted: the network's F-score above the mirror's. On the test split it leads by
  // 0.006 (README.md), on these 24 samples by 0.008: too thin a margin for a subset to hold.
}

}  // namespace echosight::completion

namespace echosight::completion {

// Issue #23: the completer marks each output point measured (one of its input points, copied
// unchanged by the symmetry fusion or keep_input) or inferred, and gives it the label of its
// nearest input point - what object_completed.ply and the glasses show. Checked on the shipped
// network, with the fusion (the default) and without it (keep_input's copies then come after the
// network's points and pass the outlier filter or not).
TEST(ShippedCompletionWeights, OutputPointsAreMarkedMeasuredOrInferred) {
  const std::string path = shipped_completion_source_dir() + "/inference/weights/mvpcc_cpu.esw";
  const std::vector<CompletionSample> samples = shipped_completion_validation(1);
  ASSERT_FALSE(samples.empty());
  const CompletionSample& s = samples[0];
  std::vector<float> metres(s.input.size());
  for (std::size_t i = 0; i < s.input.size(); ++i)
    metres[i] = s.input[i] * s.scale + s.centre[i % 3];
  const std::size_t n = s.input.size() / 3;
  std::vector<std::uint8_t> labels(n);
  for (std::size_t i = 0; i < n; ++i) labels[i] = s.input[3 * i] > 0 ? 2 : 1;  // by side
  for (bool symmetry : {true, false}) {
    SymmetryOptions so;
    so.enabled = symmetry;
    std::string error;
    const seg::WeightLoad w = seg::read_weight_file(path);
    ASSERT_TRUE(w.error.empty()) << w.error;
    ObjectCompleter c(MvpccKernel::load(w.file, &error), 2500, {}, so);
    const std::size_t m = c.complete(metres.data(), n, nullptr, labels.data());
    ASSERT_GT(m, n / 2);
    std::size_t measured = 0, exact = 0;
    for (std::size_t i = 0; i < m; ++i) {
      const Eigen::Vector3f p = c.points()[i];
      bool is_input = false;
      std::uint8_t nearest_label = 0;
      float best = 1e30f;
      for (std::size_t k = 0; k < n; ++k) {
        const float d = (p - Eigen::Vector3f(metres[3 * k], metres[3 * k + 1], metres[3 * k + 2]))
                            .squaredNorm();
        if (d < best) best = d, nearest_label = labels[k];
        is_input = is_input || d < 1e-12f;
      }
      ASSERT_LE(c.measured()[i], 1);
      measured += c.measured()[i];
      exact += is_input;
      EXPECT_EQ(c.measured()[i], is_input ? 1 : 0) << i << (symmetry ? " (fusion)" : "");
      EXPECT_EQ(c.labels()[i], nearest_label) << i;
    }
    if (symmetry) {
      EXPECT_EQ(measured, n) << "the fusion keeps every measured point";
    }
    EXPECT_GT(measured, 0u);
    EXPECT_LT(measured, m) << "and the network adds some";
    EXPECT_EQ(measured, exact);
  }
}

}  // namespace echosight::completion
