// echosight-completion-dataset: writes the multi-view completion dataset (docs/file-formats.md,
// "Completion dataset"; docs/completion.md).
#include <cstdio>
#include <iostream>

#include "inference/completion/completion_dataset.h"
#include "inference/dataset/airplane_layouts.h"
#include "pipeline/cli/cli_app.h"

int main(int argc, char** argv) {
  using namespace echosight::completion;
  echosight::cli::App app{
      "Writes the multi-view completion dataset: procedural airplanes and ships (and any "
      "--mesh STL/OBJ/PLY), each turned, sliced by a random plane through its centroid, "
      "vertex-shifted and down-sampled to each --points size; ground truth = the mesh ray cast "
      "into 4 XYZ views (tetrahedral cameras, normalised object frame). Split 60/10/30 by "
      "object. Files: DIR/train.escmp, val.escmp, test.escmp, dataset.json, COMMAND.txt."};
  CompletionDatasetOptions opt;
  std::vector<std::string> meshes;
  app.add_option("--out", opt.out_dir, "output folder")->required();
  app.add_option("--seed", opt.seed, "random seed (same seed, same files)")->capture_default_str();
  app.add_option("--count", opt.objects, "procedural objects (one pair per --points size each)")
      ->capture_default_str();
  app.add_option("--points", opt.input_sizes, "input sizes (sparse points per pair)")
      ->capture_default_str();
  app.add_option("--size", opt.image_size, "view height and width in pixels (paper: 256)")
      ->capture_default_str();
  app.add_option("--edge", opt.edge, "procedural triangle size in metres")->capture_default_str();
  app.add_option("--shift", opt.pair.shift,
                 "vertex shifting sigma, share of the bounding-box diagonal")
      ->capture_default_str();
  app.add_option("--airplanes", opt.airplanes,
                 "procedural airplane layouts: classic (the shipped weights' generator), seen, "
                 "unseen, all, train_families, held_out_families (docs/segmentation.md "
                 "\"Airplane layouts and family mixes\")")
      ->check(echosight::cli::IsMember(echosight::seg::airplane_mix_names()))
      ->capture_default_str();
  app.add_option("--ships", opt.ships,
                 "procedural ship layouts: classic (the shipped weights' generator), seen, "
                 "unseen, all, train_families, held_out_families (docs/segmentation.md "
                 "\"Ship layouts and family mixes\")")
      ->check(echosight::cli::IsMember(echosight::seg::ship_mix_names()))
      ->capture_default_str();
  app.add_option("--mesh", meshes, "extra STL / OBJ / PLY meshes (family 2)")
      ->check(echosight::cli::ExistingFile);
  bool quiet = false;
  app.add_flag("--quiet", quiet, "no progress bar");
  ECHOSIGHT_CLI_PARSE(app, argc, argv);
  for (int i = 0; i < argc; ++i) opt.command_line += (i ? " " : "") + std::string(argv[i]);
  for (const auto& path : meshes) {
    MeshLoadResult l = load_completion_mesh(path);
    if (!l.error.empty()) {
      std::cerr << "echosight-completion-dataset: " << l.error << "\n";
      return 1;
    }
    opt.meshes.push_back(std::move(l.mesh));
  }
  const CompletionDatasetSummary s =
      generate_completion_dataset(opt, [quiet](std::size_t done, std::size_t total) {
        if (quiet) return;
        const int w = 40, filled = static_cast<int>(w * done / total);
        std::fprintf(stderr, "\r[%.*s%*s] %zu/%zu objects", filled,
                     "########################################", w - filled, "", done, total);
        if (done == total) std::fputc('\n', stderr);
      });
  if (!s.error.empty()) {
    std::cerr << "echosight-completion-dataset: " << s.error << "\n";
    return 1;
  }
  std::cout << "train " << s.samples[0] << ", val " << s.samples[1] << ", test " << s.samples[2]
            << " pairs in " << opt.out_dir << " (truth views " << 100.0 * s.truth_fill
            << " % foreground, " << s.truth_dropped << " hits outside the cube)\n";
  return 0;
}
