// The completion network: shapes of both sizes, the weight file round trip, and a short
// training on a few generated pairs in which the reconstruction error goes down.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdio>
#include <filesystem>

#include "inference/completion/completion_dataset.h"
#include "inference/training/mvpcc_torch.h"
#include "inference/training/train_completion.h"

namespace echosight::completion {
namespace {

namespace fs = std::filesystem;

MvpccSpec tiny() { return {32, 4, 3, 4}; }

TEST(MvpccTorch, BothSizesGiveViewsOfTheirInputShape) {
  torch::NoGradGuard ng;
  for (const MvpccSpec& s : {MvpccSpec::cpu(), MvpccSpec::paper()}) {
    ASSERT_EQ(s.check(), "");
    MvpccGenerator g(s);
    const torch::Tensor y = g->forward(torch::rand({1, 4, 3, s.size, s.size}));
    EXPECT_EQ(y.sizes(), (std::vector<std::int64_t>{1, 4, 3, s.size, s.size}));
    EXPECT_GE(y.min().item<float>(), 0.0f);
    EXPECT_LE(y.max().item<float>(), 1.0f);
    PatchDiscriminator d(s);
    const torch::Tensor x = torch::rand({2, 3, s.size, s.size});
    EXPECT_EQ(d->forward(x, x).size(1), 1);
  }
  EXPECT_NE(MvpccSpec({100, 8, 3, 4}).check(), "");
}

TEST(MvpccTorch, FusionMixesViews) {
  // Changing one view's input changes the other views' outputs: the fusion carries it.
  torch::NoGradGuard ng;
  torch::manual_seed(2);
  MvpccGenerator g(tiny());
  g->eval();
  torch::Tensor x = torch::rand({1, 4, 3, 32, 32});
  const torch::Tensor a = g->forward(x);
  x[0][0] = torch::rand({3, 32, 32});
  const torch::Tensor b = g->forward(x);
  EXPECT_GT((a[0][2] - b[0][2]).abs().max().item<float>(), 1e-6f);
}

TEST(MvpccTorch, WeightFileRoundTripAndRefusal) {
  torch::NoGradGuard ng;
  torch::manual_seed(3);
  MvpccGenerator a(tiny()), b(tiny());
  ASSERT_EQ(b->import_weights(a->export_weights()), "");
  const torch::Tensor x = torch::rand({1, 4, 3, 32, 32});
  EXPECT_TRUE(torch::equal(a->forward(x), b->forward(x)));
  MvpccGenerator c(MvpccSpec{32, 8, 3, 4});
  EXPECT_NE(c->import_weights(a->export_weights()).find("architecture"), std::string::npos);
}

TEST(MvpccTorch, SobelLossSeesEdgesAndObjectLossOnlyTheObject) {
  torch::Tensor flat = torch::full({1, 3, 16, 16}, 0.5f), step = flat.clone();
  step.narrow(3, 8, 8).fill_(0.9f);
  EXPECT_EQ(sobel_magnitude_mse(flat, flat + 0.1).item<float>(), 0.0f);  // no edges either way
  EXPECT_GT(sobel_magnitude_mse(flat, step).item<float>(), 0.01f);
  torch::Tensor truth = torch::zeros({1, 3, 8, 8});
  truth.narrow(2, 0, 4).fill_(0.6f);  // top half foreground
  torch::Tensor pred = truth.clone();
  pred.narrow(2, 4, 4).fill_(0.3f);  // error only on the background
  EXPECT_EQ(object_mse(pred, truth).item<float>(), 0.0f);
  pred.narrow(2, 0, 4).fill_(0.5f);
  EXPECT_GT(object_mse(pred, truth).item<float>(), 0.0f);
}

// 4 training pairs of 32 x 32 (6 objects, 800 points) in dir/data.
CompletionRead tiny_training_pairs(const fs::path& dir) {
  CompletionDatasetOptions d;
  d.out_dir = (dir / "data").string();
  d.objects = 6;
  d.image_size = 32;
  d.input_sizes = {800};
  d.pair.dense_points = 6000;
  const std::string e = generate_completion_dataset(d, {}).error;
  if (!e.empty()) return CompletionRead{{}, {}, e};
  return read_completion_dataset(d.out_dir + "/train.escmp");
}

// A run of the tiny network on those pairs: one pair per step, 1 thread, no progress bar.
CompletionTrainOptions tiny_run(const LossWeights& loss, int epochs, const fs::path& out) {
  CompletionTrainOptions o;
  o.spec = tiny();
  o.loss = loss;
  o.epochs = epochs;
  o.batch = 1;
  o.learning_rate = 2e-3;
  o.threads = 1;
  o.progress = false;
  o.out_dir = out.string();
  return o;
}

// The mean MSE of a run's first two and of its last ten steps, printed.
std::pair<double, double> first_and_last_mse(const CompletionTrainResult& r, const char* what) {
  const double first = (r.step_mse[0] + r.step_mse[1]) / 2;
  double last = 0;
  for (std::size_t k = r.step_mse.size() - 10; k < r.step_mse.size(); ++k)
    last += r.step_mse[k] / 10;
  std::printf("%s: MSE %.4f -> %.4f over %zu steps\n", what, first, last, r.step_mse.size());
  return {first, last};
}

TEST(CompletionTrainSmoke, ReconstructionErrorGoesDownAndSeedsRepeat) {
  const fs::path dir =
      fs::temp_directory_path() / ("echosight_ctrain_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  const CompletionRead tr = tiny_training_pairs(dir);
  ASSERT_EQ(tr.error, "");
  // `methods` on the [0, 1] scale: on the 8-bit scale its Sobel term (weight 500) leads and
  // its MSE falls only to about 0.73x in these 200 steps (docs/completion.md).
  LossWeights methods01 = LossWeights::methods();
  methods01.pixel_scale = 1;
  for (const LossWeights& loss : {LossWeights::results(), methods01, LossWeights::l1_only()}) {
    CompletionTrainOptions o = tiny_run(loss, 50, dir / "run");  // 4 pairs: 200 steps
    const CompletionTrainResult r = train_completion(tr.samples, {}, o);
    ASSERT_EQ(r.error, "");
    ASSERT_GE(r.step_mse.size(), 100u);
    const auto [first, last] = first_and_last_mse(r, "preset");
    EXPECT_LT(last, 0.6 * first) << "MSE " << first << " -> " << last;
    EXPECT_TRUE(fs::exists(dir / "run" / "best.esw"));
    o.out_dir.clear();
    o.epochs = 2;
    const CompletionTrainResult a = train_completion(tr.samples, {}, o);
    const CompletionTrainResult b = train_completion(tr.samples, {}, o);
    EXPECT_EQ(a.step_mse, b.step_mse);
  }
  fs::remove_all(dir);
}

// --depth-weight: L1 plus the depth term still learns, and the term is in the gradient (the
// runs part after the first step, whose MSE is measured before any update).
TEST(CompletionTrainSmoke, DepthTermLearnsAndChangesTheRun) {
  const fs::path dir =
      fs::temp_directory_path() / ("echosight_ctrain_depth_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  const CompletionRead tr = tiny_training_pairs(dir);
  ASSERT_EQ(tr.error, "");
  LossWeights depth = LossWeights::l1_only();
  depth.depth = 0.05;
  const CompletionTrainResult r = train_completion(tr.samples, {}, tiny_run(depth, 50, dir / "a"));
  ASSERT_EQ(r.error, "");
  ASSERT_GE(r.step_mse.size(), 100u);
  const auto [first, last] = first_and_last_mse(r, "l1 + depth 0.05");
  EXPECT_LT(last, 0.6 * first);
  CompletionTrainOptions o = tiny_run(depth, 1, dir / "b");
  o.out_dir.clear();
  const CompletionTrainResult with = train_completion(tr.samples, {}, o);
  o.loss = LossWeights::l1_only();
  const CompletionTrainResult without = train_completion(tr.samples, {}, o);
  ASSERT_GE(with.step_mse.size(), 3u);
  EXPECT_EQ(with.step_mse[0], without.step_mse[0]);
  EXPECT_NE(with.step_mse[2], without.step_mse[2]);
  fs::remove_all(dir);
}

TEST(CompletionTrainSmoke, InitResumesFromACheckpointAndRefusesABadOne) {
  const fs::path dir =
      fs::temp_directory_path() / ("echosight_cinit_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  const CompletionRead tr = tiny_training_pairs(dir);
  ASSERT_EQ(tr.error, "");
  const CompletionTrainOptions o = tiny_run(LossWeights::l1_only(), 25, dir / "run");
  const CompletionTrainResult first = train_completion(tr.samples, {}, o);
  ASSERT_EQ(first.error, "");
  CompletionTrainOptions resume = o;
  resume.out_dir.clear();
  resume.epochs = 1;
  resume.init_weights = (dir / "run" / "last.esw").string();
  const CompletionTrainResult again = train_completion(tr.samples, {}, resume);
  ASSERT_EQ(again.error, "");
  // The resumed run starts where the first ended, far below a fresh network's first steps.
  EXPECT_LT(again.step_mse.front(), 0.5 * first.step_mse.front())
      << again.step_mse.front() << " against " << first.step_mse.front();
  {
    std::FILE* f = std::fopen((dir / "bad.esw").c_str(), "wb");
    ASSERT_TRUE(f);
    std::fputs("not a weight file", f);
    std::fclose(f);
  }
  resume.init_weights = (dir / "bad.esw").string();
  const CompletionTrainResult bad = train_completion(tr.samples, {}, resume);
  EXPECT_NE(bad.error.find("bad.esw"), std::string::npos) << bad.error;
  EXPECT_TRUE(bad.epochs.empty());
  resume.init_weights = (dir / "run" / "last.esw").string();
  resume.spec.base = 8;  // another architecture than the checkpoint's
  const CompletionTrainResult other = train_completion(tr.samples, {}, resume);
  EXPECT_NE(other.error.find("architecture"), std::string::npos) << other.error;
  fs::remove_all(dir);
}

}  // namespace
}  // namespace echosight::completion
