// echosight-train-completion: trains the multi-view completion network (docs/completion.md).
#include <fstream>
#include <iostream>

#include "inference/training/malloc_tuning.h"
#include "inference/training/train_completion.h"
#include "pipeline/cli/cli_app.h"

int main(int argc, char** argv) {
  using namespace echosight::completion;
  echosight::training::keep_freed_memory_for_reuse();  // 1.4-2.8x faster epochs: see its header
  echosight::cli::App app{
      "Trains the multi-view completion network (shared encoder per view, fusion, shared "
      "decoder, PatchGAN discriminator) on DATA/train.escmp, validating on DATA/val.escmp. "
      "Writes OUT/best.esw (lowest validation MSE), OUT/last.esw, OUT/train_log.csv, "
      "OUT/COMMAND.txt."};
  CompletionTrainOptions o;
  std::string data, preset = "cpu", loss = "results";
  app.add_option("--data", data, "dataset folder (echosight-completion-dataset --out)")
      ->required()
      ->check(echosight::cli::ExistingDirectory);
  app.add_option("--out", o.out_dir, "output folder")->required();
  app.add_option("--preset", preset, "network size: cpu (128 x 128, base 16) or paper (256, 64)")
      ->check(echosight::cli::IsMember({"cpu", "paper"}))
      ->capture_default_str();
  app.add_option("--loss", loss,
                 "loss weights: results (the paper's best: object 3, MSE 2, adversarial 10, "
                 "feature matching 10), methods (the paper's: MSE 5, adversarial 40, Sobel 500) "
                 "or l1 (ours, shipped: L1 alone; docs/completion.md says why)")
      ->check(echosight::cli::IsMember({"results", "methods", "l1"}))
      ->capture_default_str();
  app.add_option("--epochs", o.epochs, "epochs")->capture_default_str();
  app.add_option("--batch", o.batch, "objects per batch (x 4 views)")->capture_default_str();
  app.add_option("--lr", o.learning_rate, "Adam learning rate")->capture_default_str();
  app.add_option("--seed", o.seed, "seed (weights init and shuffle)")->capture_default_str();
  app.add_option("--threads", o.threads, "torch threads")->capture_default_str();
  app.add_option("--max-steps", o.max_steps, "stop after this many steps (0: none)")
      ->capture_default_str();
  app.add_option("--init", o.init_weights,
                 "start the generator from this weight file (a checkpoint of the same "
                 "architecture; the discriminator and optimiser start afresh)")
      ->check(echosight::cli::ExistingFile);
  int base = 0;
  app.add_option("--base", base, "first encoder width instead of the preset's (0: the preset's)")
      ->check(echosight::cli::NonNegativeNumber);
  double time_limit_min = 0;
  app.add_option("--time-limit-min", time_limit_min,
                 "wall-clock budget: no epoch is started that would end after it (0: none)")
      ->check(echosight::cli::NonNegativeNumber)
      ->capture_default_str();
  double pixel_scale = 255;
  app.add_option("--pixel-scale", pixel_scale,
                 "the pixel terms (MSE, Sobel, object) are squared errors of views scaled by "
                 "this: 255 = 8-bit pixel values, as the paper's images; 1 = the [0, 1] views")
      ->check(echosight::cli::PositiveNumber)
      ->capture_default_str();
  double depth_weight = 0;
  app.add_option("--depth-weight", depth_weight,
                 "adds this times the mean absolute depth error (along each view's axis, 8-bit "
                 "units) over the truth's foreground pixels to the loss preset's terms")
      ->check(echosight::cli::NonNegativeNumber)
      ->capture_default_str();
  ECHOSIGHT_CLI_PARSE(app, argc, argv);
  o.time_limit_s = 60.0 * time_limit_min;
  o.spec = preset == "paper" ? MvpccSpec::paper() : MvpccSpec::cpu();
  if (base > 0) o.spec.base = base;
  o.loss = loss == "methods" ? LossWeights::methods()
           : loss == "l1"    ? LossWeights::l1_only()
                             : LossWeights::results();
  o.loss.pixel_scale = pixel_scale;
  o.loss.depth = depth_weight;
  const CompletionRead tr = read_completion_dataset(data + "/train.escmp");
  const CompletionRead va = read_completion_dataset(data + "/val.escmp");
  for (const auto* r : {&tr, &va})
    if (!r->error.empty()) {
      std::cerr << "echosight-train-completion: " << r->error << "\n";
      return 1;
    }
  const CompletionTrainResult res = train_completion(tr.samples, va.samples, o);
  if (!res.error.empty()) {
    std::cerr << "echosight-train-completion: " << res.error << "\n";
    return 1;
  }
  std::ofstream cmd(o.out_dir + "/COMMAND.txt");
  for (int i = 0; i < argc; ++i) cmd << (i ? " " : "") << argv[i];
  cmd << "\n";
  std::cout << "best weights: " << res.best_weights << " (" << res.epochs.size() << " epochs"
            << (res.stopped_by_time_limit ? ", stopped by --time-limit-min" : "") << ")\n";
  return 0;
}
