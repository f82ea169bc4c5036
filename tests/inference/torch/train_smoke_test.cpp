// A short training on a small generated set: the loss goes down, checkpoints are written and
// load into the kernel, and a seed gives the same run.
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>

#include "inference/dataset/dataset_generator.h"
#include "inference/kernel/pointnet_kernel.h"
#include "inference/training/train_seg.h"

using namespace echosight::seg;
namespace fs = std::filesystem;

namespace {
PointNetSpec tiny() {
  PointNetSpec s = PointNetSpec::cpu(8);
  s.tnet_conv = {16, 32, 64};
  s.tnet_fc = {32, 16};
  s.mlp1 = {16, 16};
  s.mlp2 = {16, 32, 64};
  s.head = {32, 16};
  return s;
}

// A 10-object dataset generated into dir/data: its first 8 training samples (few, seen many
// times: the network must fit them, a proof that it learns, not a figure of merit) and its
// validation samples. Returns what went wrong, or "".
std::string smoke_data(const fs::path& dir, std::vector<DatasetSample>* few,
                       std::vector<DatasetSample>* val) {
  fs::remove_all(dir);
  DatasetOptions d;
  d.out_dir = (dir / "data").string();
  d.objects = 10;
  d.points = 1024;
  d.seed = 1;
  if (std::string e = generate_dataset(d, nullptr).error; !e.empty()) return e;
  const DatasetRead tr = read_dataset(d.out_dir + "/train.esseg");
  DatasetRead va = read_dataset(d.out_dir + "/val.esseg");
  if (!tr.error.empty() || !va.error.empty()) return tr.error + va.error;
  few->assign(tr.samples.begin(), tr.samples.begin() + 8);
  *val = std::move(va.samples);
  return "";
}

// The tiny network on one thread, no augmentation, quiet.
TrainOptions smoke_options(int epochs) {
  TrainOptions o;
  o.spec = tiny();
  o.epochs = epochs;
  o.batch = 4;
  o.learning_rate = 3e-3;
  o.jitter = 0;
  o.rotate = false;
  o.threads = 1;
  o.progress = false;
  return o;
}
}  // namespace

TEST(TrainSmoke, LossDecreasesAndCheckpointsLoad) {
  const fs::path dir =
      fs::temp_directory_path() / ("echosight_train_" + std::to_string(::getpid()));
  std::vector<DatasetSample> few, val;
  ASSERT_EQ(smoke_data(dir, &few, &val), "");
  TrainOptions o = smoke_options(25);
  o.out_dir = (dir / "run").string();
  const TrainResult r = train_segmentation(few, val, o);
  ASSERT_EQ(r.error, "");
  ASSERT_EQ(r.epochs.size(), 25u);
  for (const auto& e : r.epochs)
    std::printf("epoch %d loss %.4f acc %.3f val acc %.3f\n", e.epoch, e.train_loss,
                e.train_accuracy, e.val_accuracy);
  const auto mean_loss = [&](std::size_t from, std::size_t to) {
    double s = 0;
    for (std::size_t i = from; i < to; ++i) s += r.epochs[i].train_loss;
    return s / double(to - from);
  };
  EXPECT_LT(mean_loss(20, 25), 0.8 * mean_loss(0, 5));
  EXPECT_GT(r.epochs.back().train_accuracy, r.epochs.front().train_accuracy + 0.1);
  const WeightLoad wl = read_weight_file(r.best_weights);
  ASSERT_EQ(wl.error, "");
  std::string error;
  EXPECT_TRUE(PointNetKernel::load(wl.file, &error)) << error;
  EXPECT_TRUE(fs::exists(dir / "run" / "train_log.csv"));
  // Deterministic by seed.
  o.epochs = 1;
  o.out_dir.clear();
  const TrainResult a = train_segmentation(few, val, o);
  const TrainResult b = train_segmentation(few, val, o);
  EXPECT_EQ(a.epochs[0].train_loss, b.epochs[0].train_loss);
  EXPECT_EQ(a.epochs[0].val_loss, b.epochs[0].val_loss);
  EXPECT_FALSE(a.stopped_by_time_limit);
  // A budget shorter than one epoch: the first epoch runs (it measures the pace), no second
  // starts, and the result says why.
  o.epochs = 5;
  o.time_limit_s = 1e-6;
  const TrainResult limited = train_segmentation(few, val, o);
  ASSERT_EQ(limited.error, "");
  EXPECT_EQ(limited.epochs.size(), 1u);
  EXPECT_TRUE(limited.stopped_by_time_limit);
  // Random 256-point subsets of the clouds: still learns, and the subsets repeat by seed.
  o.time_limit_s = 0;
  o.epochs = 25;
  o.train_points = 256;
  const TrainResult sub = train_segmentation(few, val, o);
  ASSERT_EQ(sub.error, "");
  ASSERT_EQ(sub.epochs.size(), 25u);
  EXPECT_LT(sub.epochs[24].train_loss + sub.epochs[23].train_loss + sub.epochs[22].train_loss,
            0.8 * (sub.epochs[0].train_loss + sub.epochs[1].train_loss + sub.epochs[2].train_loss));
  o.epochs = 1;
  EXPECT_EQ(train_segmentation(few, val, o).epochs[0].train_loss, sub.epochs[0].train_loss);
  fs::remove_all(dir);
}

TEST(TrainSmoke, BalancedWeightsAreInverseFrequencies) {
  DatasetSample s;
  s.labels = {0, 0, 0, 1};
  const auto w = class_weights({s}, 3, true);
  EXPECT_NEAR(w[0], 4.0 / (3 * 3), 1e-12);
  EXPECT_NEAR(w[1], 4.0 / (3 * 1), 1e-12);
  EXPECT_EQ(w[2], 0.0);
  EXPECT_EQ(class_weights({s}, 3, false)[1], 1.0);
}

// --init: a run started from a checkpoint starts where that one ended (its first epoch's loss
// well below a fresh run's), a file that is not a weight file and one of another architecture
// are refused with the file's name.
TEST(TrainSmoke, InitResumesFromACheckpointAndRefusesABadOne) {
  const fs::path dir =
      fs::temp_directory_path() / ("echosight_train_init_" + std::to_string(::getpid()));
  std::vector<DatasetSample> few, val;
  ASSERT_EQ(smoke_data(dir, &few, &val), "");
  TrainOptions o = smoke_options(20);
  o.out_dir = (dir / "first").string();
  const TrainResult first = train_segmentation(few, val, o);
  ASSERT_EQ(first.error, "");
  o.epochs = 1;
  o.out_dir.clear();
  const TrainResult fresh = train_segmentation(few, val, o);
  o.init_weights = (dir / "first" / "last.esw").string();
  const TrainResult resumed = train_segmentation(few, val, o);
  ASSERT_EQ(resumed.error, "");
  ASSERT_EQ(resumed.epochs.size(), 1u);
  std::printf("first epoch loss: fresh %.4f, resumed %.4f (checkpoint's last epoch %.4f)\n",
              fresh.epochs[0].train_loss, resumed.epochs[0].train_loss,
              first.epochs.back().train_loss);
  EXPECT_LT(resumed.epochs[0].train_loss, 0.8 * fresh.epochs[0].train_loss);

  const std::string bad = (dir / "bad.esw").string();
  std::ofstream(bad) << "not a weight file";
  o.init_weights = bad;
  const TrainResult refused = train_segmentation(few, val, o);
  EXPECT_NE(refused.error.find(bad), std::string::npos) << refused.error;
  EXPECT_TRUE(refused.epochs.empty());
  o.init_weights = (dir / "first" / "last.esw").string();
  o.spec.mlp1 = {16, 24};  // another architecture
  const TrainResult other = train_segmentation(few, val, o);
  EXPECT_NE(other.error.find("last.esw"), std::string::npos) << other.error;
  EXPECT_TRUE(other.epochs.empty());
  fs::remove_all(dir);
}

// --recalibrate-bn: with the whole training set in one batch, the first layer's recalibrated
// running mean and variance are exactly those of its outputs over every point of the unaugmented
// training clouds (a linear layer of the points: W mean(x) + b and w^T cov(x) w, unbiased), and
// they differ from the statistics training left.
TEST(TrainSmoke, RecalibratedBatchNormIsTheTrainingCloudsStatistics) {
  const fs::path dir =
      fs::temp_directory_path() / ("echosight_train_recal_" + std::to_string(::getpid()));
  std::vector<DatasetSample> few, val;
  ASSERT_EQ(smoke_data(dir, &few, &val), "");
  TrainOptions o = smoke_options(3);
  o.batch = static_cast<int>(few.size());
  o.train_points = 256;
  o.rotate = true;
  o.jitter = 0.01;
  o.recalibrate_batch_norm = true;
  o.out_dir = (dir / "run").string();
  const TrainResult r = train_segmentation(few, val, o);
  ASSERT_EQ(r.error, "");
  ASSERT_TRUE(r.recalibrated);
  EXPECT_EQ(r.recalibrated_weights, o.out_dir + "/recalibrated.esw");
  EXPECT_GE(r.recalibrated_stats.val_class_mean, 0.0);
  EXPECT_LE(r.recalibrated_stats.val_accuracy, 1.0);
  const WeightLoad rec = read_weight_file(r.recalibrated_weights);
  const WeightLoad best = read_weight_file(r.best_weights);
  ASSERT_EQ(rec.error, "");
  ASSERT_EQ(best.error, "");
  std::string error;
  ASSERT_TRUE(PointNetKernel::load(rec.file, &error)) << error;

  double mean[3] = {0, 0, 0}, cov[3][3] = {};
  double n = 0;
  for (const auto& s : few)
    for (std::size_t p = 0; p < s.labels.size(); ++p, n += 1)
      for (int a = 0; a < 3; ++a) mean[a] += s.xyz[3 * p + static_cast<std::size_t>(a)];
  for (double& m : mean) m /= n;
  for (const auto& s : few)
    for (std::size_t p = 0; p < s.labels.size(); ++p)
      for (int a = 0; a < 3; ++a)
        for (int b = 0; b < 3; ++b)
          cov[a][b] += (s.xyz[3 * p + static_cast<std::size_t>(a)] - mean[a]) *
                       (s.xyz[3 * p + static_cast<std::size_t>(b)] - mean[b]);
  const auto* w = rec.file.find("tnet.conv0.weight");
  const auto* bias = rec.file.find("tnet.conv0.bias");
  const auto* rm = rec.file.find("tnet.conv0.bn.running_mean");
  const auto* rv = rec.file.find("tnet.conv0.bn.running_var");
  const auto* trained_rm = best.file.find("tnet.conv0.bn.running_mean");
  ASSERT_TRUE(w && bias && rm && rv && trained_rm);
  double moved = 0;
  for (std::size_t o = 0; o < rm->data.size(); ++o) {
    const float* wr = w->data.data() + 3 * o;
    double m = bias->data[o], v = 0;
    for (int a = 0; a < 3; ++a) {
      m += wr[a] * mean[a];
      for (int b = 0; b < 3; ++b) v += wr[a] * wr[b] * cov[a][b];
    }
    v /= n - 1;
    EXPECT_NEAR(rm->data[o], m, 1e-4) << "channel " << o;
    EXPECT_NEAR(rv->data[o], v, 1e-3 * v + 1e-6) << "channel " << o;
    moved = std::max(moved, std::fabs(double(rm->data[o]) - trained_rm->data[o]));
  }
  EXPECT_GT(moved, 1e-4) << "training's statistics should differ from the recalibrated ones";
  fs::remove_all(dir);
}

TEST(TrainSmoke, AugmentedSamplesAreCountedRepeatBySeedAndStillLearn) {
  const fs::path dir =
      fs::temp_directory_path() / ("echosight_train_aug_" + std::to_string(::getpid()));
  std::vector<DatasetSample> few, val;
  ASSERT_EQ(smoke_data(dir, &few, &val), "");
  TrainOptions o = smoke_options(25);
  o.train_points = 256;
  o.augment.gap_probability = 0.5;
  o.augment.outlier_fraction = 0.05;
  const TrainResult r = train_segmentation(few, val, o);
  ASSERT_EQ(r.error, "");
  ASSERT_EQ(r.epochs.size(), 25u);
  // 8 samples an epoch, 25 epochs; about half of them with a gap; 13 echoes in each 256 points.
  EXPECT_EQ(r.augmented_samples, 200u);
  EXPECT_GT(r.gap_samples, 60u);
  EXPECT_LT(r.gap_samples, 140u);
  EXPECT_EQ(r.floating_echoes, 200u * 13u);
  EXPECT_LT(r.epochs[24].train_loss + r.epochs[23].train_loss + r.epochs[22].train_loss,
            0.8 * (r.epochs[0].train_loss + r.epochs[1].train_loss + r.epochs[2].train_loss));
  o.epochs = 1;
  const TrainResult a = train_segmentation(few, val, o);
  EXPECT_EQ(a.epochs[0].train_loss, r.epochs[0].train_loss);
  EXPECT_EQ(a.gap_samples, train_segmentation(few, val, o).gap_samples);
  fs::remove_all(dir);
}
