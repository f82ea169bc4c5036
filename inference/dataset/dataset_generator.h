#pragma once
// Writes a segmentation dataset: `objects` procedural objects (airplanes and ships alternating)
// plus any loaded meshes, each in every SceneVariant, sampled to `points` points, split 60/10/30
// by object (all variants of an object in one split) with a shuffle seeded by `seed`. Every object
// draws from its own generator seeded by (seed, object id), so a seed gives the same files.
#include <functional>
#include <string>
#include <vector>

#include "inference/dataset/labelled_mesh.h"

namespace echosight::seg {

struct DatasetOptions {
  std::string out_dir;
  std::uint64_t seed = 1;
  std::size_t objects = 100;
  std::size_t points = 1024;
  float edge = 0.004f;               // procedural triangle size, metres
  std::vector<LabelledMesh> meshes;  // extra objects (family 2)
  // The procedural airplanes: "classic" (procedural_shapes.h random_airplane, the shipped
  // weights' datasets) or a layout mix of airplane_layouts.h ("seen", "unseen", "all").
  std::string airplanes = "classic";
  // The procedural ships likewise: "classic" (random_ship) or a layout mix of ship_layouts.h.
  std::string ships = "classic";
  std::string command_line;  // written to out_dir/COMMAND.txt
  // Non-empty: each object's mesh is also written there, as object_NNNNN.ply (mesh_export.h),
  // listed in objects.csv (id, family, split, file), for scripts/scan-dataset to scan through
  // the simulator (docs/segmentation.md, "Training clouds from the scan path").
  std::string mesh_dir;
};

struct DatasetSummary {
  std::size_t samples[3] = {0, 0, 0};       // per Split
  std::vector<std::uint64_t> label_counts;  // per class, train split
  std::string error;                        // empty on success
};

// progress(done, total) is called after each object.
DatasetSummary generate_dataset(const DatasetOptions& opt,
                                const std::function<void(std::size_t, std::size_t)>& progress);

// The split of each object id (0..objects-1): a seeded shuffle, then 60 % train, 10 % val, rest
// test.
std::vector<std::uint8_t> split_objects(std::size_t objects, std::uint64_t seed);

}  // namespace echosight::seg
