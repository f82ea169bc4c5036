#pragma once
// What the two trainers (train_seg.h, train_completion.h) share around their epoch loops:
//  - EpochBudget, the --time-limit-min rule: no epoch is started that, at the pace of the
//    slowest epoch so far, would end after the budget less `reserve_epochs` more epochs' time
//    (kept back for what runs after the epochs in the same budget: the segmentation trainer's
//    --recalibrate-bn takes about one epoch); the first always runs: it measures the pace. A
//    run that stops for it says so on stderr.
//  - init_from_weight_file, --init: a model starts from a weight file of its architecture; the
//    error names the file once (read_weight_file's errors already do).
// No torch in this header: the model is any type with import_weights(const WeightFile&).
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <string>

#include "inference/weights_file.h"

namespace echosight::training {

class EpochBudget {
 public:
  explicit EpochBudget(double limit_s, int reserve_epochs = 0)
      : limit_s_(limit_s), reserve_epochs_(reserve_epochs) {}
  // The rule itself: epoch `epoch` (1-based) may start after used_s of the budget, the slowest
  // epoch so far having taken slowest_s (limit_s <= 0: no budget).
  static bool fits(int epoch, double used_s, double slowest_s, double limit_s,
                   int reserve_epochs) noexcept {
    return limit_s <= 0 || epoch == 1 || used_s + slowest_s * (1 + reserve_epochs) <= limit_s;
  }
  // Whether epoch `epoch` (1-based) may start now; starts the clock of that epoch.
  bool may_start(int epoch, bool progress) {
    const auto now = std::chrono::steady_clock::now();
    if (epoch == 1) start_ = now;
    epoch_start_ = now;
    const double used = std::chrono::duration<double>(now - start_).count();
    if (fits(epoch, used, slowest_s_, limit_s_, reserve_epochs_)) return true;
    if (progress)
      std::fprintf(stderr, "time limit: %.0f s used of %.0f s, epoch %d would end after it%s\n",
                   used, limit_s_, epoch,
                   reserve_epochs_ > 0 ? " (with the time kept back for the calibration)" : "");
    return false;
  }
  // Seconds since may_start of this epoch; counts towards the pace.
  double epoch_done() {
    const double s =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - epoch_start_).count();
    slowest_s_ = std::max(slowest_s_, s);
    return s;
  }

 private:
  double limit_s_;
  int reserve_epochs_;
  double slowest_s_ = 0;
  std::chrono::steady_clock::time_point start_{}, epoch_start_{};
};

// Empty on success, else what was wrong with `path` (named once).
template <class Model>
std::string init_from_weight_file(const std::string& path, Model& model) {
  const seg::WeightLoad w = seg::read_weight_file(path);
  if (!w.error.empty()) return w.error;
  const std::string e = model.import_weights(w.file);
  return e.empty() ? e : path + ": " + e;
}

}  // namespace echosight::training
