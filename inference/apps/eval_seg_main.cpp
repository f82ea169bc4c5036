// echosight-eval-seg: evaluates a weight file with the Eigen kernel on a dataset's test split
// (OUT/metrics.json, OUT/clouds.png, OUT/COMMAND.txt), or with --scan on the voxels of a
// simulated echosightd run labelled from the simulator's truth (OUT/metrics.json, COMMAND.txt).
#include <filesystem>
#include <fstream>
#include <iostream>

#include "inference/dataset/dataset_generator.h"
#include "inference/dataset/scene.h"
#include "inference/eval/scan_eval.h"
#include "inference/eval/seg_eval.h"
#include "pipeline/cli/cli_app.h"

namespace {
// The end of either evaluation: the error (exit 1), or OUT/COMMAND.txt and the summary line.
int finish(const std::string& error, const std::string& out, int argc, char** argv,
           const std::string& what, const echosight::seg::ConfusionMatrix& m) {
  if (!error.empty()) {
    std::cerr << "echosight-eval-seg: " << error << "\n";
    return 1;
  }
  std::ofstream cmd(out + "/COMMAND.txt");
  for (int i = 0; i < argc; ++i) cmd << (i ? " " : "") << argv[i];
  cmd << "\n";
  std::cout << what << ": class mean " << m.class_mean() << ", overall " << m.overall() << ", mIoU "
            << m.mean_iou() << "\n";
  return 0;
}
}  // namespace

int main(int argc, char** argv) {
  using namespace echosight::seg;
  echosight::cli::App app{
      "Evaluates PointNet segmentation weights (the Eigen kernel) on DATA/test.esseg: "
      "OUT/metrics.json (per-class accuracy and IoU, class mean, overall, mIoU, test-set "
      "size) and OUT/clouds.png (truth | prediction of a few clouds). With --scan DIR: the "
      "voxels of a simulated echosightd run (DIR/cloud.ply), labelled from DIR/truth_surface.ply "
      "and segmented as the worker does: OUT/metrics.json."};
  std::string weights, out, data, variants = "partial";
  std::size_t pictures = 4;
  app.add_option("--weights", weights, "weight file (.esw)")
      ->required()
      ->check(echosight::cli::ExistingFile);
  app.add_option("--out", out, "output folder")->required();
  std::uint64_t seed = 1;
  std::size_t count = 1000;
  app.add_option("--data", data,
                 "dataset folder (echosight-seg-dataset --out); default: generate OUT/data with "
                 "--seed and --count");
  app.add_option("--seed", seed, "seed of the generated dataset (without --data)")
      ->capture_default_str();
  app.add_option("--count", count, "objects of the generated dataset (without --data)")
      ->capture_default_str();
  app.add_option(
         "--variants", variants,
         "test clouds: partial (sliced, one-side, buried: Table 1's protocol), complete, all")
      ->check(echosight::cli::IsMember({"all", "complete", "partial"}))
      ->capture_default_str();
  app.add_option("--pictures", pictures, "clouds drawn in clouds.png")->capture_default_str();
  int rotations = 4;
  app.add_option("--rotations", rotations,
                 "test-time turns about z: the mean of the kernel's logits over R turned copies "
                 "of each cloud; the default is the worker's ([inference] rotations), 1 is a "
                 "single pass")
      ->check(echosight::cli::Range(1, 64))
      ->capture_default_str();
  ScanEvalOptions scan;
  std::vector<double> roi;
  auto* scan_opt =
      app.add_option("--scan", scan.scan_dir,
                     "echosightd --out folder of a simulated run (cloud.ply, truth_surface.ply): "
                     "score its voxels instead of a dataset")
          ->check(echosight::cli::ExistingDirectory);
  app.add_option("--truth-radius", scan.truth_radius_m,
                 "with --scan: a voxel takes the part label of the nearest truth sample within "
                 "this (metres), else 'none'")
      ->check(echosight::cli::PositiveNumber)
      ->capture_default_str();
  app.add_option("--roi", roi,
                 "with --scan: region of interest xmin ymin zmin xmax ymax zmax (metres, base "
                 "frame); default the whole cloud")
      ->expected(6);
  SegAugmentOptions faults;
  std::uint64_t fault_seed = 1;
  const std::string fault_doc = " (docs/segmentation.md \"Scoring on faulty clouds\")";
  auto* gap_opt = app.add_option("--gap-prob", faults.gap_probability,
                                 "probability that a test cloud loses one horizontal-normal slab "
                                 "(a sweep gap), its other points drawn again to the same count" +
                                     fault_doc)
                      ->capture_default_str();
  auto* width_opt =
      app.add_option("--gap-width", faults.gap_width, "the slab's width, normalised units")
          ->capture_default_str();
  auto* echo_opt = app.add_option("--outliers", faults.outlier_fraction,
                                  "fraction of each test cloud's points replaced by floating "
                                  "echoes (uniform in its box, labelled none)")
                       ->capture_default_str();
  auto* fseed_opt =
      app.add_option("--fault-seed", fault_seed,
                     "seed of the faults' draw: the same seed gives every model the same clouds")
          ->capture_default_str();
  scan_opt->excludes(app.get_option("--data"));
  for (auto* o : {gap_opt, width_opt, echo_opt, fseed_opt}) scan_opt->excludes(o);
  ECHOSIGHT_CLI_PARSE(app, argc, argv);
  if (const std::string bad = seg_augment_error(faults); !bad.empty()) {
    std::cerr << "echosight-eval-seg: " << bad << "\n";
    return 1;
  }
  if (!scan.scan_dir.empty()) {
    for (std::size_t a = 0; a < 3 && roi.size() == 6; ++a) {
      scan.roi_min_m[a] = roi[a];
      scan.roi_max_m[a] = roi[a + 3];
    }
    scan.rotations = rotations;
    const ScanEvaluation r = evaluate_scan(weights, scan);
    std::string error = r.seg.error;
    if (error.empty()) {
      std::filesystem::create_directories(out);
      error = write_metrics_json(
          out + "/metrics.json", weights, r.seg,
          "\"source\": \"scan\", \"scan\": {\"dir\": \"" + scan.scan_dir +
              "\", \"cloud_voxels\": " + std::to_string(r.cloud_voxels) +
              ", \"region_voxels\": " + std::to_string(r.region_voxels) +
              ", \"truth_samples\": " + std::to_string(r.truth_samples) +
              ", \"truth_radius_m\": " + std::to_string(scan.truth_radius_m) +
              ", \"beyond_truth_radius\": " + std::to_string(r.beyond_truth_radius) + "}");
    }
    return finish(error, out, argc, argv,
                  std::to_string(r.region_voxels) + " voxels of " + scan.scan_dir, r.seg.confusion);
  }
  if (data.empty()) {
    DatasetOptions o;
    o.out_dir = data = out + "/data";
    o.seed = seed;
    o.objects = count;
    o.command_line = "echosight-seg-dataset --out " + data + " --seed " + std::to_string(seed) +
                     " --count " + std::to_string(count);
    const DatasetSummary s = generate_dataset(o, nullptr);
    if (!s.error.empty()) {
      std::cerr << "echosight-eval-seg: " << s.error << "\n";
      return 1;
    }
  }
  DatasetRead te = read_dataset(data + "/test.esseg");
  if (!te.error.empty()) {
    std::cerr << "echosight-eval-seg: " << te.error << "\n";
    return 1;
  }
  if (variants != "all")
    std::erase_if(te.samples, [&](const DatasetSample& s) {
      return (s.variant == static_cast<std::uint8_t>(SceneVariant::kComplete)) !=
             (variants == "complete");
    });
  const InjectedFaults injected = inject_faults(te.samples, faults, fault_seed);
  std::string extra;
  if (faults.active())
    extra = "\"faults\": {\"gap_probability\": " + std::to_string(faults.gap_probability) +
            ", \"gap_width\": " + std::to_string(faults.gap_width) +
            ", \"outlier_fraction\": " + std::to_string(faults.outlier_fraction) +
            ", \"seed\": " + std::to_string(fault_seed) +
            ", \"gapped_clouds\": " + std::to_string(injected.gapped_clouds) +
            ", \"gap_points\": " + std::to_string(injected.gap_points) +
            ", \"echoes\": " + std::to_string(injected.echoes) + "}";
  std::vector<std::vector<std::uint8_t>> pred;
  const SegEvaluation e = evaluate_weights(weights, te.samples, &pred, rotations);
  std::string error = e.error;
  if (error.empty()) {
    std::filesystem::create_directories(out);
    error = write_metrics_json(out + "/metrics.json", weights, e, extra);
  }
  if (error.empty()) error = write_cloud_png(out + "/clouds.png", te.samples, pred, pictures);
  std::string what = std::to_string(e.clouds) + " clouds";
  if (faults.active())
    what += " (" + std::to_string(injected.gapped_clouds) + " with a sweep gap, " +
            std::to_string(injected.echoes) + " floating echoes)";
  return finish(error, out, argc, argv, what, e.confusion);
}
