// echosight-eval-completion: scores completion on a completion test split; writes
// OUT/metrics.json, OUT/views.png and OUT/COMMAND.txt (docs/completion.md).
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>

#include "inference/completion/completion_dataset.h"
#include "inference/completion/completion_eval.h"
#include "inference/completion/mirror_symmetry.h"
#include "inference/completion/mvpcc_kernel.h"
#include "inference/weights_file.h"
#include "pipeline/cli/cli_app.h"

int main(int argc, char** argv) {
  using namespace echosight::completion;
  echosight::cli::App app{
      "Scores multi-view completion on DATA/test.escmp (or --split val) against two baselines (the "
      "input itself; "
      "mirror symmetry about the input's best plane): OUT/metrics.json (CD-L1 x1000, CD-L2 "
      "x1000, F-score at 1 % of the truth's bounding-box diagonal, per method and per input "
      "size) and OUT/views.png (input views | truth views of a few samples)."};
  std::string weights, out, data;
  std::uint64_t seed = 1;
  std::size_t count = 100, pictures = 4;
  int size = 128;
  bool baselines_only = false, quiet = false;
  app.add_option("--weights", weights, "completion network weight file (.esw)");
  app.add_flag("--baselines-only", baselines_only,
               "score only the baselines (no --weights needed)");
  app.add_option("--out", out, "output folder")->required();
  app.add_option("--data", data,
                 "dataset folder (echosight-completion-dataset --out); default: generate the test "
                 "split into OUT/data with --seed, --count and --size");
  app.add_option("--seed", seed, "seed of the generated dataset (without --data)")
      ->capture_default_str();
  app.add_option("--count", count, "objects of the generated dataset (without --data)")
      ->capture_default_str();
  app.add_option("--size", size, "view size of the generated dataset (without --data)")
      ->capture_default_str();
  app.add_option("--pictures", pictures, "samples drawn in views.png")->capture_default_str();
  std::string split = "test";
  app.add_option("--split", split,
                 "with --data: the split scored, test (test.escmp) or val (val.escmp: for "
                 "choosing settings, docs/completion.md)")
      ->check(echosight::cli::IsMember({"test", "val"}))
      ->capture_default_str();
  std::size_t limit = 0;
  app.add_option("--limit", limit,
                 "score only the first N samples of the split (0: all; samples are stored "
                 "object by object, so the first N cover the first N / 2 objects)")
      ->capture_default_str();
  BackProjectOptions back;  // the worker's defaults (docs/config.md [inference.completion])
  app.add_flag("--on-ray,!--no-on-ray", back.on_ray,
               "inpainted pixels' points on their camera rays at the predicted depth (else the "
               "predicted XYZ itself)")
      ->capture_default_str();
  app.add_flag("--view-consistency,!--no-view-consistency", back.view_consistency,
               "keep an inpainted pixel's point only where every other view has foreground")
      ->capture_default_str();
  app.add_flag("--keep-input,!--no-keep-input", back.keep_input,
               "the input points join the network's completion")
      ->capture_default_str();
  app.add_option("--threshold", back.threshold,
                 "foreground threshold of the inpainted views (encoded distance from 0)")
      ->check(echosight::cli::Range(0.0f, 1.8f))  // |encoded| <= sqrt 3
      ->capture_default_str();
  app.add_option("--erosion", back.erosion, "mask erosion passes")
      ->check(echosight::cli::Range(0, 16))
      ->capture_default_str();
  app.add_option("--sor-k", back.sor_k, "outlier removal neighbours (0: off)")
      ->check(echosight::cli::Range(0, 64))
      ->capture_default_str();
  app.add_flag("--quiet", quiet, "no progress bar");
  SymmetryOptions symmetry;  // the worker's defaults too
  app.add_flag("--symmetry,!--no-symmetry", symmetry.enabled,
               "the network's completion adds the input's reflections about its best vertical "
               "plane where the inpainted views confirm them, and its own points only in the "
               "gaps; 'network_alone' is then scored too (docs/completion.md)")
      ->capture_default_str();
  auto ranged = [&app](const char* name, auto* value, const char* help, auto lo, auto hi) {
    app.add_option(name, *value, help)->check(echosight::cli::Range(lo, hi))->capture_default_str();
  };
  ranged("--symmetry-gap", &symmetry.gap,
         "a network point joins only when farther than this from every input point and kept "
         "reflection (normalised frame: the input's diagonal is 1)",
         0.0f, 4.0f);
  ranged("--symmetry-tolerance", &symmetry.hull_tolerance,
         "pixels around a reflection's pixel in which a view must have foreground", 0, 8);
  ranged("--symmetry-depth-margin", &symmetry.depth_margin,
         "free-space test: drop a reflection lying this far in front of the inpainted depth near "
         "its pixel in some view (0: off)",
         0.0f, 4.0f);
  ranged("--symmetry-candidates", &symmetry.candidates,
         "planes tried (the search's best directions, 15 deg apart); the one the inpainted views "
         "confirm most is used",
         1, SymmetryOptions::kMaxCandidates);
  ranged("--symmetry-directions", &symmetry.mirror.directions,
         "plane normals searched (the mirror_symmetry baseline uses 128)", 1, 4096);
  ranged("--symmetry-subsample", &symmetry.mirror.subsample,
         "input points each candidate plane is scored on (the baseline uses 256)", std::size_t{1},
         std::size_t{1} << 20);
  ECHOSIGHT_CLI_PARSE(app, argc, argv);
  auto fail = [](const std::string& e) {
    std::cerr << "echosight-eval-completion: " << e << "\n";
    return 1;
  };
  std::unique_ptr<ObjectCompleter> completer, alone;
  if (!baselines_only) {
    if (weights.empty()) return fail("--weights FILE is required (or --baselines-only)");
    const echosight::seg::WeightLoad w = echosight::seg::read_weight_file(weights);
    if (!w.error.empty()) return fail(w.error);
    std::string error;
    std::unique_ptr<MvpccKernel> kernel = MvpccKernel::load(w.file, &error);
    if (!kernel) return fail(weights + ": " + error);
    if (kernel->spec().size != size && data.empty())
      size = kernel->spec().size;  // generate the test split at the network's view size
    completer = std::make_unique<ObjectCompleter>(std::move(kernel), 2500, back, symmetry);
    if (symmetry.enabled) {
      SymmetryOptions off = symmetry;
      off.enabled = false;
      alone = std::make_unique<ObjectCompleter>(MvpccKernel::load(w.file, &error), 2500, back, off);
    }
  }
  auto bar = [quiet](const char* what) {
    return [quiet, what](std::size_t done, std::size_t total) {
      if (quiet) return;
      const int w = 40, filled = static_cast<int>(w * done / total);
      std::fprintf(stderr, "\r[%.*s%*s] %zu/%zu %s", filled,
                   "########################################", w - filled, "", done, total, what);
      if (done == total) std::fputc('\n', stderr);
    };
  };
  std::filesystem::create_directories(out);
  if (data.empty()) {
    CompletionDatasetOptions o;
    o.out_dir = data = out + "/data";
    o.seed = seed;
    o.objects = count;
    o.image_size = size;
    o.splits[0] = o.splits[1] = false;
    o.command_line = "echosight-completion-dataset --out " + data + " --seed " +
                     std::to_string(seed) + " --count " + std::to_string(count) + " --size " +
                     std::to_string(size) + " (test split only)";
    const CompletionDatasetSummary s = generate_completion_dataset(o, bar("objects"));
    if (!s.error.empty()) return fail(s.error);
  }
  if (split != "test" && data.empty())
    return fail("--split " + split + " needs --data: a generated dataset has the test split only");
  const std::string split_path = data + "/" + split + ".escmp";
  CompletionRead te = read_completion_dataset(split_path);
  if (!te.error.empty()) return fail(te.error);
  if (limit > 0 && te.samples.size() > limit) te.samples.resize(limit);
  if (completer && static_cast<int>(te.header.height) != completer->spec().size)
    return fail(split_path + ": views are " + std::to_string(te.header.height) +
                " pixels, the network's " + std::to_string(completer->spec().size));
  std::vector<std::pair<std::string, CompletionMethod>> methods;
  methods.emplace_back(
      "input", [](const CompletionSample&, const std::vector<Eigen::Vector3f>& in) { return in; });
  methods.emplace_back("mirror_symmetry",
                       [](const CompletionSample&, const std::vector<Eigen::Vector3f>& in) {
                         return mirror_complete(in);
                       });
  if (completer)
    methods.emplace_back(
        "network", [&completer](const CompletionSample&, const std::vector<Eigen::Vector3f>& in) {
          const std::size_t n = completer->complete_normalised(in.data(), in.size());
          return std::vector<Eigen::Vector3f>(completer->points(), completer->points() + n);
        });
  if (alone)
    methods.emplace_back(
        "network_alone", [&alone](const CompletionSample&, const std::vector<Eigen::Vector3f>& in) {
          const std::size_t n = alone->complete_normalised(in.data(), in.size());
          return std::vector<Eigen::Vector3f>(alone->points(), alone->points() + n);
        });
  const CompletionEvaluation e = evaluate_completion(te.samples, methods, bar("samples"));
  std::string error =
      write_completion_metrics(out + "/metrics.json", e, te.header, baselines_only ? "" : weights);
  if (error.empty())
    error = write_views_png(out + "/views.png", te.samples, pictures, 0, completer.get());
  if (!error.empty()) return fail(error);
  std::ofstream cmd(out + "/COMMAND.txt");
  for (int i = 0; i < argc; ++i) cmd << (i ? " " : "") << argv[i];
  cmd << "\n";
  std::cout << e.samples << " samples of " << e.objects << " objects:";
  for (const auto& [name, ms] : e.methods)
    std::cout << "  " << name << " CD-L1 " << ms.mean.cd_l1 << " CD-L2 " << ms.mean.cd_l2
              << " F@1% " << ms.mean.fscore;
  std::cout << "\n";
  return 0;
}
