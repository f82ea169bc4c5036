#pragma once
// The reconstruction-accuracy benchmark (docs/accuracy.md): named scenes, each an echosightd
// config in pipeline/eval/scenes/NAME.toml; a run writes the effective config to DIR/config.toml,
// runs the real daemon on it as a subprocess (`echosightd --fast --no-realtime -q --config ...
// --out DIR/run`), rebuilds the scene from the same config for exact distances and labels, and
// writes DIR/metrics.json and DIR/accuracy.png.
//
// Quick mode (CI): the same scene with shorter passes (pass_length_scale 0.25, one grid pass, one
// pass per tilt angle, a 12 s freehand / vertical scan); the gtest suite runs every scene so.
//
// Contract: main-thread tool code; allocates; throws std::runtime_error naming what failed (the
// scene file, the daemon's exit status and its stderr file, a missing output).
#include <string>
#include <vector>

#include "pipeline/eval/accuracy_metrics.h"

namespace echosight {

struct AccuracyScene {
  std::string name;
  std::string description;
  // Quick-mode thresholds the CI test holds the scene to.
  double quick_max_mean_mm = 1.0;
  double quick_min_completeness = 0.8;
  bool in_table = true;  // false: the echo filter's tuning scene, kept out of docs/accuracy.md
  double quick_max_outliers = 1.0;  // share of output voxels > 5 mm from the truth (1 = unbounded)
};

const std::vector<AccuracyScene>& accuracy_scenes();
const AccuracyScene* find_accuracy_scene(const std::string& name);

struct AccuracyRunOptions {
  std::string out_dir;
  std::string scenes_dir;  // holds NAME.toml
  std::string echosightd;  // path of the daemon
  bool quick = false;
  double tau_m = 2e-3;
  // Extra config settings "section.key=value" (value in TOML syntax), applied after the scene
  // file and --quick: for tuning runs (e.g. "echo.noise_k=5").
  std::vector<std::string> overrides;
};

struct AccuracyRun {
  AccuracyReport report;
  std::string metrics_path, figure_path;
  double daemon_wall_s = 0;
};

AccuracyRun run_accuracy_scene(const AccuracyScene& scene, const AccuracyRunOptions& options);

// metrics.json (docs/file-formats.md): top-level accuracy_mean_mm, accuracy_p95_mm,
// completeness_2mm, chamfer_l1_mm, fscore_2mm (tau = 2 mm), outliers_5mm (share of cloud points
// more than 5 mm from the true surface), then "objects" with the same keys per group. Keys are
// named for tau = 2 mm; another tau is written under "tau_mm".
std::string accuracy_json(const std::string& scene, bool quick, double tau_m,
                          const AccuracyReport& r);

}  // namespace echosight
