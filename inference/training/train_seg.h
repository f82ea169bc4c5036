#pragma once
// Trains the PointNet segmentation network (libtorch, CPU): categorical cross-entropy with
// optional balanced class weights (w_c = total / (classes * count_c) over the training labels,
// 0 for an absent class), Adam, learning rate halved every `lr_halve_every` epochs, on-the-fly
// Gaussian jitter and a random turn about z. Deterministic for a seed and thread count
// (torch::manual_seed, at::set_num_threads, our own shuffle). No torch in this header.
#include <functional>
#include <string>
#include <vector>

#include "inference/dataset/dataset_file.h"
#include "inference/dataset/seg_augment.h"
#include "inference/pointnet_spec.h"
#include "inference/seg_metrics.h"

namespace echosight::seg {

struct TrainOptions {
  PointNetSpec spec = PointNetSpec::cpu(8);
  int epochs = 60;
  int batch = 16;
  double learning_rate = 1e-3;
  int lr_halve_every = 20;
  bool balanced = true;
  double jitter = 0.01;  // sigma of the per-epoch coordinate jitter (normalised units)
  bool rotate = true;    // random turn about z per sample and epoch
  // Sweep gaps and floating echoes drawn into each training sample (seg_augment.h), before the
  // turn and the jitter; off by default. When active it also draws the train_points subset
  // (from a DatasetRng of the seed, not torch's), so runs without it are unchanged.
  SegAugmentOptions augment;
  // Points per training cloud (0: all): each sample of a batch is a fresh random subset of
  // its cloud. PointNet's cost is linear in the points, so 512 of 1024 halves an epoch;
  // validation always uses whole clouds, the size the kernel runs at.
  int train_points = 0;
  std::uint64_t seed = 1;
  int threads = 2;
  // Wall-clock budget in seconds (0: none): no epoch is started that, at the pace of the
  // slowest epoch so far, would end after it. The shipped model's budget is 3600 s.
  double time_limit_s = 0;
  std::string out_dir;   // checkpoints and log; empty: none written
  bool progress = true;  // progress bar on stderr
  // A weight file of the same architecture to start from (empty: fresh weights from the seed):
  // a run continued from a checkpoint, with its own learning-rate schedule from epoch 1.
  std::string init_weights;
  // After the epochs, re-estimate every batch norm's running mean and variance (a plain average
  // over the training clouds, whole and unaugmented) on the best epoch's weights, or on
  // init_weights when no epoch ran; the result is OUT/recalibrated.esw. Why: a run on
  // train_points subsets leaves the statistics of those subsets (momentum 0.1, the last few
  // batches weighing most), while the kernel runs whole clouds, whose max-pooled global
  // feature is larger than a subset's.
  bool recalibrate_batch_norm = false;
  // With recalibrate_batch_norm: then add alpha log(prior_c) to the output bias of each class c
  // (prior: the training labels' class frequencies), alpha in [0, 1] in steps of 0.05 chosen
  // on the validation split for the largest min(class mean, overall). Why: balanced class
  // weights train for equal priors, which maximises the class mean and costs overall accuracy
  // on the frequent 'none'; alpha = 1 is the correction back to the true priors (logit
  // adjustment, Menon et al. 2021), 0 leaves the balanced model.
  bool adjust_logits = false;
};

struct EpochStats {
  int epoch = 0;
  double learning_rate = 0;
  double train_loss = 0, train_accuracy = 0;
  double val_loss = 0, val_accuracy = 0, val_class_mean = 0, val_miou = 0;
  double seconds = 0;
};

struct TrainResult {
  std::vector<EpochStats> epochs;
  bool stopped_by_time_limit = false;  // fewer than `epochs` epochs ran
  std::vector<double> class_weights;
  std::string best_weights;  // path of the best (validation class mean) weight file, if written
  // With recalibrate_batch_norm: the recalibrated model's validation scores and its file.
  bool recalibrated = false;
  EpochStats recalibrated_stats;
  double logit_alpha = 0;  // with adjust_logits: the alpha chosen
  std::string recalibrated_weights;
  // With augment active: training samples drawn, those given a gap, floating echoes added.
  std::uint64_t augmented_samples = 0, gap_samples = 0, floating_echoes = 0;
  std::string error;
};

TrainResult train_segmentation(const std::vector<DatasetSample>& train,
                               const std::vector<DatasetSample>& val, const TrainOptions& opt);

// Class weights of the labels of `samples` (balanced) or all ones.
std::vector<double> class_weights(const std::vector<DatasetSample>& samples, int classes,
                                  bool balanced);

}  // namespace echosight::seg
