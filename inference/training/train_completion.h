#pragma once
// Trains the multi-view completion network (libtorch, CPU): a conditional GAN (pix2pix style)
// on completion pairs (completion/completion_dataset_file.h). Input views: project_points of
// the sample's sparse input (computed here, not stored); target: its truth views. Generator
// loss: the LossWeights preset (mvpcc_spec.h) of MSE, adversarial (BCE with logits against
// "real"), Sobel-magnitude MSE, object MSE, L1 (the pixel terms on pixel_scale, 8-bit, values)
// and feature matching (L1 between the discriminator's activations on truth and on output);
// the discriminator runs only when an adversarial or feature-matching weight is set; its
// loss: BCE of truth as real and output as fake, halved. Adam (lr, betas 0.5 / 0.999) for both.
// Progress bar, a checkpoint of the generator each epoch (OUT/last.esw) and at the best validation
// MSE (OUT/best.esw), OUT/train_log.csv. Deterministic for a seed and thread count
// (torch::manual_seed, at::set_num_threads, our own shuffle). No torch in this header.
#include <string>
#include <vector>

#include "inference/completion/completion_dataset_file.h"
#include "inference/completion/mvpcc_spec.h"

namespace echosight::completion {

struct CompletionTrainOptions {
  MvpccSpec spec = MvpccSpec::cpu();
  LossWeights loss = LossWeights::results();
  int epochs = 50;
  int batch = 4;
  double learning_rate = 2e-4;
  std::uint64_t seed = 1;
  int threads = 2;
  std::size_t max_steps = 0;  // stop after this many generator steps (0: no limit)
  // Wall-clock budget in seconds: no epoch is started that would end after it (judged by the
  // slowest epoch so far; 0: none).
  double time_limit_s = 0;
  std::string out_dir;       // checkpoints and log; empty: none written
  std::string init_weights;  // start the generator from this .esw (empty: seeded init)
  bool progress = true;
};

struct CompletionEpochStats {
  int epoch = 0;
  double g_loss = 0, d_loss = 0, train_mse = 0, val_mse = 0, seconds = 0;
};

struct CompletionTrainResult {
  std::vector<CompletionEpochStats> epochs;
  std::vector<double> step_mse;        // training MSE of every generator step
  bool stopped_by_time_limit = false;  // fewer than `epochs` epochs ran
  std::string best_weights;
  std::string error;
};

CompletionTrainResult train_completion(const std::vector<CompletionSample>& train,
                                       const std::vector<CompletionSample>& val,
                                       const CompletionTrainOptions& opt);

}  // namespace echosight::completion
