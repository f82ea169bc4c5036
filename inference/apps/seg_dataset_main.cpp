// echosight-seg-dataset: writes the labelled segmentation dataset (docs/file-formats.md,
// "Segmentation dataset").
#include <cstdio>
#include <iostream>

#include "inference/dataset/airplane_layouts.h"
#include "inference/dataset/dataset_generator.h"
#include "inference/dataset/mesh_file.h"
#include "inference/dataset/scan_samples.h"
#include "inference/dataset/ship_layouts.h"
#include "inference/seg_classes.h"
#include "pipeline/cli/cli_app.h"

int main(int argc, char** argv) {
  using namespace echosight::seg;
  echosight::cli::App app{
      "Writes a PointNet segmentation dataset: procedural airplanes and ships on a seabed with "
      "clutter and noise, in four variants each (complete, sliced, one-side, buried), sampled to "
      "N points by farthest point sampling, split 60/10/30 by object. Files: DIR/train.esseg, "
      "val.esseg, test.esseg, dataset.json, COMMAND.txt."};
  DatasetOptions opt;
  std::vector<std::string> objs;
  app.add_option("--out", opt.out_dir, "output folder")->required();
  app.add_option("--seed", opt.seed, "random seed (same seed, same files)")->capture_default_str();
  app.add_option("--count", opt.objects, "procedural objects (4 samples each)")
      ->capture_default_str();
  app.add_option("--points", opt.points, "points per cloud")->capture_default_str();
  app.add_option("--edge", opt.edge, "procedural triangle size in metres")->capture_default_str();
  app.add_option("--airplanes", opt.airplanes,
                 "procedural airplane layouts: classic (the shipped weights' generator), seen "
                 "(under-wing / pylon engines, conventional / T tails, low / mid wings), unseen "
                 "(rear-fuselage / propeller engines, V / twin tails, high wings), all, "
                 "train_families (36 of the 48 engine / wing / tail families), "
                 "held_out_families (the other 12); each mix also breaks parts off and fouls "
                 "15 % of them (docs/segmentation.md)")
      ->check(echosight::cli::IsMember(airplane_mix_names()))
      ->capture_default_str();
  app.add_option("--ships", opt.ships,
                 "procedural ship layouts: classic (the shipped weights' generator), seen "
                 "(merchant / V hulls, bridge aft / midships, plain deck / funnels), unseen "
                 "(barges / sailing yachts, bridge forward, cranes / masts), all, "
                 "train_families (36 of the 48 hull / bridge / topside families), "
                 "held_out_families (the other 12); each mix also wrecks 15 %, lays 20 % on their "
                 "side and fouls 15 % (docs/segmentation.md)")
      ->check(echosight::cli::IsMember(ship_mix_names()))
      ->capture_default_str();
  app.add_option("--mesh,--obj", objs,
                 "extra part-labelled STL / OBJ / PLY meshes (labels as docs/file-formats.md "
                 "\"Scene meshes\": body, wing, tail, engine, hull, deck, superstructure, funnel)")
      ->check(echosight::cli::ExistingFile);
  auto* export_option =
      app.add_option("--export-meshes", opt.mesh_dir,
                     "also write each object's mesh there (object_NNNNN.ply, objects.csv), for "
                     "scripts/scan-dataset to scan through the simulator");
  std::string scans;
  auto* scans_option =
      app.add_option(
             "--from-scans", scans,
             "instead of drawing scenes: one sample per simulated scan in this folder "
             "(scripts/scan-dataset's output: objects.csv and an echosightd --out folder per "
             "object), its voxels cropped to the object, labelled from the simulator's truth "
             "and sampled to --points; --seed seeds the sampling, the splits are the objects'")
          ->check(echosight::cli::ExistingDirectory);
  scans_option->excludes(export_option);
  ECHOSIGHT_CLI_PARSE(app, argc, argv);
  for (int i = 0; i < argc; ++i) opt.command_line += (i ? " " : "") + std::string(argv[i]);
  if (!scans.empty()) {
    ScanDatasetOptions so;
    so.scans_dir = scans;
    so.out_dir = opt.out_dir;
    so.seed = opt.seed;
    so.crop.points = opt.points;
    so.command_line = opt.command_line;
    const ScanDatasetSummary r =
        generate_scan_dataset(so, [](std::size_t done, std::size_t total, const std::string& note) {
          if (!note.empty()) std::fprintf(stderr, "\rskipped: %s\n", note.c_str());
          std::fprintf(stderr, "\r%zu/%zu scans", done, total);
          if (done == total) std::fputc('\n', stderr);
        });
    if (!r.error.empty()) {
      std::cerr << "echosight-seg-dataset: " << r.error << "\n";
      return 1;
    }
    std::cout << "train " << r.samples[0] << ", val " << r.samples[1] << ", test " << r.samples[2]
              << " samples (" << r.skipped << " scans skipped) in " << opt.out_dir << "\n";
    return 0;
  }
  for (const auto& path : objs) {
    MeshFileLoad l = load_labelled_mesh_file(path);
    if (!l.error.empty()) {
      std::cerr << "echosight-seg-dataset: " << l.error << "\n";
      return 1;
    }
    opt.meshes.push_back(std::move(l.mesh));
  }
  const DatasetSummary s = generate_dataset(opt, [](std::size_t done, std::size_t total) {
    const int w = 40, filled = static_cast<int>(w * done / total);
    std::fprintf(stderr, "\r[%.*s%*s] %zu/%zu objects", filled,
                 "########################################", w - filled, "", done, total);
    if (done == total) std::fputc('\n', stderr);
  });
  if (!s.error.empty()) {
    std::cerr << "echosight-seg-dataset: " << s.error << "\n";
    return 1;
  }
  std::cout << "train " << s.samples[0] << ", val " << s.samples[1] << ", test " << s.samples[2]
            << " samples in " << opt.out_dir << "\n";
  return 0;
}
