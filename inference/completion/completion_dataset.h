#pragma once
// Writes a completion dataset (completion_dataset_file.h): `objects` procedural objects
// (airplanes and ships alternating, inference/dataset/procedural_shapes.h) plus any loaded meshes
// (STL / OBJ / PLY through the simulator's pipeline/sim/mesh_io.h), each made into one training
// pair (training_pairs.h) per input size (800 and 2500 points by default), split 60 / 10 / 30 by
// object with seg::split_objects (all pairs of an object in one split). Every object draws from
// its own generator seeded by (seed, object id), so a seed gives the same files; `splits` picks
// which files are written (the evaluation tool generates only the test split).
#include <functional>
#include <string>
#include <vector>

#include "inference/completion/training_pairs.h"
#include "inference/dataset/airplane_layouts.h"
#include "inference/dataset/labelled_mesh.h"
#include "inference/dataset/ship_layouts.h"

namespace echosight::completion {

struct CompletionDatasetOptions {
  std::string out_dir;
  std::uint64_t seed = 1;
  std::size_t objects = 100;
  std::vector<std::size_t> input_sizes = {800, 2500};
  int image_size = 128;  // views are image_size x image_size
  float camera_distance = 3.0f;
  float edge = 0.004f;  // procedural triangle size, metres
  PairOptions pair;
  std::vector<seg::LabelledMesh> meshes;  // extra objects (family 2), after the procedural ones
  // The procedural airplanes: "classic" (the shipped weights' datasets) or a layout mix of
  // inference/dataset/airplane_layouts.h ("seen", "unseen", "all").
  std::string airplanes = "classic";
  // The procedural ships likewise: "classic" or a mix of inference/dataset/ship_layouts.h.
  std::string ships = "classic";
  bool splits[3] = {true, true, true};  // train, val, test
  std::string command_line;             // written to out_dir/COMMAND.txt
};

struct CompletionDatasetSummary {
  std::size_t samples[3] = {0, 0, 0};  // per split
  std::size_t truth_dropped = 0;       // ground-truth hits outside the encodable cube, all pairs
  double truth_fill = 0;               // mean share of foreground pixels in the truth views
  std::string error;                   // empty on success
};

// progress(done, total) after each object.
CompletionDatasetSummary generate_completion_dataset(
    const CompletionDatasetOptions& opt,
    const std::function<void(std::size_t, std::size_t)>& progress);

// The mesh of object `id` (procedural for id < opt.objects, else opt.meshes[id - objects]) and
// its family; the generator's per-object random stream continues from `rng`. mix, ship_mix: the
// airplanes' and ships' layout mixes (airplane_mix_option(opt.airplanes),
// ship_mix_option(opt.ships)); nullptr is the classic generator.
seg::LabelledMesh dataset_object(const CompletionDatasetOptions& opt, std::size_t id,
                                 seg::DatasetRng& rng, std::uint8_t* family,
                                 const seg::AirplaneMix* mix = nullptr,
                                 const seg::ShipMix* ship_mix = nullptr);
std::uint64_t completion_object_seed(std::uint64_t seed, std::size_t id);

// A simulator mesh (pipeline/sim/mesh_io.h) as a LabelledMesh.
struct MeshLoadResult {
  seg::LabelledMesh mesh;
  std::string error;
};
MeshLoadResult load_completion_mesh(const std::string& path);

}  // namespace echosight::completion
