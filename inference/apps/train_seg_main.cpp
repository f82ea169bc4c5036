// echosight-train-seg: trains the PointNet segmentation network on a dataset written by
// echosight-seg-dataset; writes OUT/best.esw, OUT/last.esw, OUT/train_log.csv, OUT/COMMAND.txt.
#include <filesystem>
#include <fstream>
#include <iostream>

#include "inference/dataset/dataset_file.h"
#include "inference/dataset/scene.h"
#include "inference/training/malloc_tuning.h"
#include "inference/training/train_seg.h"
#include "pipeline/cli/cli_app.h"

int main(int argc, char** argv) {
  using namespace echosight::seg;
  echosight::training::keep_freed_memory_for_reuse();  // 1.4-2.8x faster epochs: see its header
  echosight::cli::App app{
      "Trains the PointNet segmentation network (libtorch, CPU) on DATA/train.esseg, "
      "validating on DATA/val.esseg (of every --data folder, joined); checkpoints OUT/last.esw "
      "every epoch, OUT/best.esw "
      "at the best validation class mean; log OUT/train_log.csv."};
  std::vector<std::string> data;
  std::string out, preset = "cpu", variants = "all";
  TrainOptions opt;
  bool unbalanced = false;
  app.add_option("--data", data,
                 "dataset folder (echosight-seg-dataset --out); given more than once (e.g. "
                 "centroid clouds and --from-scans clouds), their train and their val splits are "
                 "joined")
      ->required();
  app.add_option("--out", out, "output folder")->required();
  app.add_option("--preset", preset, "network widths: cpu or paper")
      ->check(echosight::cli::IsMember({"cpu", "paper"}))
      ->capture_default_str();
  app.add_option("--variants", variants,
                 "training/validation samples: all, complete (complete shapes only) or partial "
                 "(sliced, one-side, buried, scan)")
      ->check(echosight::cli::IsMember({"all", "complete", "partial"}))
      ->capture_default_str();
  app.add_option("--epochs", opt.epochs)->capture_default_str();
  app.add_option("--batch", opt.batch)->capture_default_str();
  app.add_option("--lr", opt.learning_rate,
                 "initial learning rate (halved every --lr-halve-every epochs)")
      ->capture_default_str();
  app.add_option("--lr-halve-every", opt.lr_halve_every)->capture_default_str();
  app.add_option("--jitter", opt.jitter, "on-the-fly coordinate jitter sigma")
      ->capture_default_str();
  app.add_option("--train-points", opt.train_points,
                 "points per training cloud, a fresh random subset each batch (0: all); "
                 "validation uses whole clouds")
      ->check(echosight::cli::NonNegativeNumber)
      ->capture_default_str();
  app.add_option("--seed", opt.seed)->capture_default_str();
  app.add_option("--init", opt.init_weights,
                 "weight file (.esw, same preset and classes) to start from instead of fresh "
                 "weights; the learning-rate schedule starts again at --lr");
  app.add_option("--threads", opt.threads)->capture_default_str();
  double time_limit_min = 0;
  app.add_option("--time-limit-min", time_limit_min,
                 "wall-clock budget: no epoch is started that would end after it, with one "
                 "epoch's time kept back for --recalibrate-bn when given (0: none)")
      ->check(echosight::cli::NonNegativeNumber)
      ->capture_default_str();
  int skip = -1;
  app.add_option("--skip", skip,
                 "mlp2 layers whose outputs join mlp1's in the local feature (default: the "
                 "preset's, 2 for cpu and 0 for paper; at most the preset's mlp2 layers - 1)")
      ->check(echosight::cli::NonNegativeNumber);
  app.add_flag("--recalibrate-bn", opt.recalibrate_batch_norm,
               "after the epochs, re-estimate the batch norms' statistics on whole training "
               "clouds (best epoch's weights, or --init's with --epochs 0); writes "
               "OUT/recalibrated.esw");
  app.add_flag("--adjust-logits", opt.adjust_logits,
               "with --recalibrate-bn: add alpha log(class prior) to the output biases, alpha "
               "in [0, 1] chosen on the validation split for the best min(class mean, overall)");
  app.add_option("--gap-prob", opt.augment.gap_probability,
                 "probability that a training sample loses one horizontal-normal slab of its "
                 "points (a sweep gap; docs/segmentation.md)")
      ->capture_default_str();
  app.add_option("--gap-width", opt.augment.gap_width,
                 "the slab's width, normalised units (the cloud fits the unit sphere)")
      ->capture_default_str();
  app.add_option("--outliers", opt.augment.outlier_fraction,
                 "fraction of each training sample's points replaced by floating echoes "
                 "(uniform in its box, labelled none)")
      ->capture_default_str();
  bool no_rotate = false;
  app.add_flag("--no-rotate", no_rotate, "no random turn about z (on-the-fly augmentation)");
  app.add_flag("--unbalanced", unbalanced, "unit class weights instead of balanced ones");
  ECHOSIGHT_CLI_PARSE(app, argc, argv);
  if (opt.adjust_logits && !opt.recalibrate_batch_norm) {
    std::cerr << "echosight-train-seg: --adjust-logits needs --recalibrate-bn\n";
    return 1;
  }
  if (const std::string e = seg_augment_error(opt.augment); !e.empty()) {
    std::cerr << "echosight-train-seg: " << e << "\n";
    return 1;
  }
  opt.balanced = !unbalanced;
  opt.rotate = !no_rotate;
  opt.out_dir = out;
  opt.time_limit_s = 60.0 * time_limit_min;
  DatasetRead tr = read_datasets(data, Split::kTrain);
  DatasetRead va = read_datasets(data, Split::kVal);
  for (const DatasetRead* d : {&tr, &va})
    if (!d->error.empty()) {
      std::cerr << "echosight-train-seg: " << d->error << "\n";
      return 1;
    }
  opt.spec = preset == "paper" ? PointNetSpec::paper(static_cast<int>(tr.header.class_count))
                               : PointNetSpec::cpu(static_cast<int>(tr.header.class_count));
  if (skip >= 0) {
    if (skip >= static_cast<int>(opt.spec.mlp2.size())) {
      std::cerr << "echosight-train-seg: --skip " << skip << " is not less than the preset's "
                << opt.spec.mlp2.size() << " mlp2 layers\n";
      return 1;
    }
    opt.spec.skip = skip;
  }
  const auto keep = [&](std::vector<DatasetSample>& v) {
    if (variants == "all") return;
    const bool complete = variants == "complete";
    std::erase_if(v, [&](const DatasetSample& s) {
      return (s.variant == static_cast<std::uint8_t>(SceneVariant::kComplete)) != complete;
    });
  };
  keep(tr.samples);
  keep(va.samples);
  std::filesystem::create_directories(out);
  std::ofstream cmd(out + "/COMMAND.txt");
  for (int i = 0; i < argc; ++i) cmd << (i ? " " : "") << argv[i];
  cmd << "\n";
  cmd.close();  // now: a run stopped by a signal keeps its command next to its checkpoints
  std::cerr << "training " << opt.spec.architecture() << " on " << tr.samples.size()
            << " samples (validation " << va.samples.size() << "), " << opt.threads << " threads\n";
  const TrainResult r = train_segmentation(tr.samples, va.samples, opt);
  if (!r.error.empty()) {
    std::cerr << "echosight-train-seg: " << r.error << "\n";
    return 1;
  }
  if (!r.best_weights.empty())
    std::cout << "best weights: " << r.best_weights << " (" << r.epochs.size() << " epochs"
              << (r.stopped_by_time_limit ? ", stopped by --time-limit-min" : "") << ")\n";
  if (r.augmented_samples > 0)
    std::cout << "augmentation: " << r.gap_samples << " of " << r.augmented_samples
              << " training samples given a sweep gap, " << r.floating_echoes
              << " floating echoes\n";
  if (r.recalibrated)
    std::cout << "recalibrated weights: " << r.recalibrated_weights << " (validation class mean "
              << r.recalibrated_stats.val_class_mean << ", overall "
              << r.recalibrated_stats.val_accuracy
              << (opt.adjust_logits ? ", logit alpha " + std::to_string(r.logit_alpha) : "")
              << ")\n";
  return 0;
}
