#include "inference/completion/completion_dataset.h"

#include <filesystem>
#include <fstream>

#include "inference/completion/completion_dataset_file.h"
#include "inference/dataset/airplane_layouts.h"
#include "inference/dataset/dataset_generator.h"
#include "inference/dataset/procedural_shapes.h"
#include "pipeline/sim/mesh_io.h"

namespace echosight::completion {

std::uint64_t completion_object_seed(std::uint64_t seed, std::size_t id) {
  // splitmix64 of (seed, id), salted so a completion set and a segmentation set with the same
  // seed do not share random streams.
  std::uint64_t z = (seed ^ 0x636f6d706c657465ULL) * 0x9e3779b97f4a7c15ULL + id + 1;
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
  return z ^ (z >> 31);
}

seg::LabelledMesh dataset_object(const CompletionDatasetOptions& opt, std::size_t id,
                                 seg::DatasetRng& rng, std::uint8_t* family,
                                 const seg::AirplaneMix* mix, const seg::ShipMix* ship_mix) {
  if (id < opt.objects) {
    *family = static_cast<std::uint8_t>(id % 2);
    return id % 2 == 0 ? seg::procedural_airplane(rng, opt.edge, mix)
                       : seg::procedural_ship(rng, opt.edge, ship_mix);
  }
  *family = 2;
  return opt.meshes[id - opt.objects];
}

MeshLoadResult load_completion_mesh(const std::string& path) {
  MeshLoadResult r;
  try {
    const TriangleMesh m = load_mesh(path);
    r.mesh.vertices.reserve(m.vertices.size());
    for (const auto& v : m.vertices) r.mesh.vertices.push_back(v.cast<float>());
    r.mesh.faces = m.faces;
    r.mesh.face_labels = m.labels;
  } catch (const std::exception& e) {
    r.error = e.what();
  }
  return r;
}

CompletionDatasetSummary generate_completion_dataset(
    const CompletionDatasetOptions& opt,
    const std::function<void(std::size_t, std::size_t)>& progress) {
  CompletionDatasetSummary sum;
  std::error_code ec;
  std::filesystem::create_directories(opt.out_dir, ec);
  if (ec) {
    sum.error = opt.out_dir + ": cannot create (" + ec.message() + ")";
    return sum;
  }
  if (opt.image_size < 8 || opt.image_size > 1024 || opt.input_sizes.empty()) {
    sum.error = "image size must be 8..1024 and at least one input size given";
    return sum;
  }
  const seg::AirplaneMix* mix = seg::airplane_mix_option(opt.airplanes, &sum.error);
  if (!sum.error.empty()) return sum;
  const seg::ShipMix* ship_mix = seg::ship_mix_option(opt.ships, &sum.error);
  if (!sum.error.empty()) return sum;
  const std::size_t total = opt.objects + opt.meshes.size();
  const std::vector<std::uint8_t> split = seg::split_objects(total, opt.seed);
  const char* names[3] = {"train.escmp", "val.escmp", "test.escmp"};
  CompletionWriter writers[3];
  for (int s = 0; s < 3; ++s) {
    if (!opt.splits[s]) continue;
    CompletionHeader h;
    h.height = h.width = static_cast<std::uint32_t>(opt.image_size);
    h.camera_distance = opt.camera_distance;
    h.split = static_cast<std::uint32_t>(s);
    h.seed = opt.seed;
    for (std::uint8_t x : split) h.sample_count += x == s ? opt.input_sizes.size() : 0;
    const std::string e = writers[s].open(opt.out_dir + "/" + names[s], h);
    if (!e.empty()) {
      sum.error = e;
      return sum;
    }
  }
  const ViewRig rig(opt.image_size, opt.image_size, opt.camera_distance);
  double fill = 0;
  std::size_t pairs = 0;
  for (std::size_t id = 0; id < total; ++id) {
    const int s = split[id];
    if (opt.splits[s]) {
      seg::DatasetRng rng(completion_object_seed(opt.seed, id));
      std::uint8_t family = 0;
      const seg::LabelledMesh mesh = dataset_object(opt, id, rng, &family, mix, ship_mix);
      for (std::size_t n : opt.input_sizes) {
        PairResult p = make_training_pair(mesh, n, rig, opt.pair, rng);
        if (!p.error.empty()) {
          sum.error =
              "object " + std::to_string(id) + " (" + std::to_string(n) + " points): " + p.error;
          return sum;
        }
        CompletionSample cs;
        cs.object_id = static_cast<std::uint32_t>(id);
        cs.family = family;
        cs.input.reserve(p.pair.input.size() * 3);
        for (const auto& q : p.pair.input) cs.input.insert(cs.input.end(), {q.x(), q.y(), q.z()});
        for (int a = 0; a < 3; ++a) cs.centre[a] = p.pair.centre[a];
        cs.scale = p.pair.scale;
        fill += static_cast<double>(p.pair.truth.foreground_count()) /
                static_cast<double>(p.pair.truth.pixel_count());
        ++pairs;
        sum.truth_dropped += p.pair.truth_dropped;
        cs.truth = std::move(p.pair.truth);
        const std::string e = writers[s].append(cs);
        if (!e.empty()) {
          sum.error = e;
          return sum;
        }
        ++sum.samples[s];
      }
    }
    if (progress) progress(id + 1, total);
  }
  for (int s = 0; s < 3; ++s) {
    if (!opt.splits[s]) continue;
    const std::string e = writers[s].finish();
    if (!e.empty()) {
      sum.error = e;
      return sum;
    }
  }
  sum.truth_fill = pairs ? fill / static_cast<double>(pairs) : 0;
  std::ofstream js(opt.out_dir + "/dataset.json");
  js << "{\n  \"seed\": " << opt.seed << ",\n  \"objects\": " << total
     << ",\n  \"procedural_objects\": " << opt.objects << ",\n  \"image_size\": " << opt.image_size
     << ",\n  \"camera_distance\": " << opt.camera_distance << ",\n  \"input_sizes\": [";
  for (std::size_t i = 0; i < opt.input_sizes.size(); ++i)
    js << (i ? ", " : "") << opt.input_sizes[i];
  js << "],\n  \"samples\": {\"train\": " << sum.samples[0] << ", \"val\": " << sum.samples[1]
     << ", \"test\": " << sum.samples[2] << "},\n  \"truth_fill\": " << sum.truth_fill
     << ",\n  \"truth_dropped_hits\": " << sum.truth_dropped << "\n}\n";
  std::ofstream cmd(opt.out_dir + "/COMMAND.txt");
  cmd << opt.command_line << "\n";
  return sum;
}

}  // namespace echosight::completion
