#include "inference/dataset/dataset_generator.h"

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>

#include "inference/dataset/airplane_layouts.h"
#include "inference/dataset/dataset_file.h"
#include "inference/dataset/mesh_export.h"
#include "inference/dataset/procedural_shapes.h"
#include "inference/dataset/scene.h"
#include "inference/dataset/ship_layouts.h"
#include "inference/seg_classes.h"

namespace echosight::seg {

namespace {
constexpr SceneVariant kVariants[] = {SceneVariant::kComplete, SceneVariant::kSliced,
                                      SceneVariant::kOneSide, SceneVariant::kBuried};
constexpr std::size_t kVariantCount = 4;

std::uint64_t object_seed(std::uint64_t seed, std::size_t id) {
  std::uint64_t z = seed * 0x9e3779b97f4a7c15ULL + id + 1;
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
  return z ^ (z >> 31);
}
}  // namespace

std::vector<std::uint8_t> split_objects(std::size_t objects, std::uint64_t seed) {
  std::vector<std::size_t> order(objects);
  for (std::size_t i = 0; i < objects; ++i) order[i] = i;
  DatasetRng rng(object_seed(seed, ~std::size_t{0}));
  for (std::size_t i = objects; i > 1; --i)
    std::swap(order[i - 1], order[static_cast<std::size_t>(rng.unit() * static_cast<double>(i))]);
  const auto n_train = static_cast<std::size_t>(std::llround(0.6 * static_cast<double>(objects)));
  const auto n_val = static_cast<std::size_t>(std::llround(0.1 * static_cast<double>(objects)));
  std::vector<std::uint8_t> split(objects);
  for (std::size_t r = 0; r < objects; ++r)
    split[order[r]] = static_cast<std::uint8_t>(r < n_train ? 0 : r < n_train + n_val ? 1 : 2);
  return split;
}

DatasetSummary generate_dataset(const DatasetOptions& opt,
                                const std::function<void(std::size_t, std::size_t)>& progress) {
  DatasetSummary sum;
  sum.label_counts.assign(kSegClassCount, 0);
  std::error_code ec;
  std::filesystem::create_directories(opt.out_dir, ec);
  if (ec) {
    sum.error = opt.out_dir + ": cannot create (" + ec.message() + ")";
    return sum;
  }
  const AirplaneMix* mix = airplane_mix_option(opt.airplanes, &sum.error);
  if (!sum.error.empty()) return sum;
  const ShipMix* ship_mix = ship_mix_option(opt.ships, &sum.error);
  if (!sum.error.empty()) return sum;
  const std::size_t total = opt.objects + opt.meshes.size();
  const std::vector<std::uint8_t> split = split_objects(total, opt.seed);
  std::ofstream objects_csv;
  if (!opt.mesh_dir.empty()) {
    std::filesystem::create_directories(opt.mesh_dir, ec);
    objects_csv.open(opt.mesh_dir + "/objects.csv");
    if (ec || !objects_csv) {
      sum.error = opt.mesh_dir + ": cannot create objects.csv there";
      return sum;
    }
    objects_csv << "id,family,split,file\n";
  }
  DatasetWriter writers[3];
  for (std::uint8_t s : split) sum.samples[s] += kVariantCount;
  for (int s = 0; s < 3; ++s) {
    DatasetHeader h;
    h.class_count = kSegClassCount;
    h.points = static_cast<std::uint32_t>(opt.points);
    h.split = static_cast<Split>(s);
    h.seed = opt.seed;
    h.sample_count = sum.samples[s];
    sum.error = writers[s].open(opt.out_dir + "/" + split_file_name(h.split), h);
    if (!sum.error.empty()) return sum;
  }
  for (std::size_t id = 0; id < total; ++id) {
    DatasetRng rng(object_seed(opt.seed, id));
    std::uint8_t family = 2;
    LabelledMesh generated;
    const LabelledMesh* mesh = nullptr;
    if (id < opt.objects) {
      family = static_cast<std::uint8_t>(id % 2);
      generated = family == 1 ? procedural_ship(rng, opt.edge, ship_mix)
                              : procedural_airplane(rng, opt.edge, mix);
      mesh = &generated;
    } else {
      mesh = &opt.meshes[id - opt.objects];
    }
    if (objects_csv.is_open()) {
      char name[32];
      std::snprintf(name, sizeof name, "object_%05zu.ply", id);
      sum.error = write_labelled_ply(*mesh, opt.mesh_dir + "/" + name);
      if (!sum.error.empty()) return sum;
      objects_csv << id << ',' << int(family) << ',' << split_name(static_cast<Split>(split[id]))
                  << ',' << name << '\n';
    }
    for (SceneVariant v : kVariants) {
      DatasetSample s;
      SampledCloud c;
      bool ok = false;
      // A partial scene can come out too small for `points`: draw it again.
      for (int attempt = 0; attempt < 20 && !ok; ++attempt)
        ok = sample_cloud(make_scene(*mesh, v, rng), opt.points, rng, &c);
      if (!ok) {
        sum.error = "object " + std::to_string(id) + " (" + std::string(scene_variant_name(v)) +
                    "): scene has fewer than " + std::to_string(opt.points) + " points";
        return sum;
      }
      s.object_id = static_cast<std::uint32_t>(id);
      s.family = family;
      s.variant = static_cast<std::uint8_t>(v);
      std::copy(c.centre, c.centre + 3, s.centre);
      s.scale = c.scale;
      s.xyz = std::move(c.xyz);
      s.labels = std::move(c.labels);
      if (split[id] == 0)
        for (std::uint8_t l : s.labels) ++sum.label_counts[l];
      sum.error = writers[split[id]].append(s);
      if (!sum.error.empty()) return sum;
    }
    if (progress) progress(id + 1, total);
  }
  for (auto& w : writers) {
    sum.error = w.finish();
    if (!sum.error.empty()) return sum;
  }
  std::ofstream(opt.out_dir + "/COMMAND.txt") << opt.command_line << "\n";
  std::ofstream js(opt.out_dir + "/dataset.json");
  js << "{\n  \"seed\": " << opt.seed << ",\n  \"airplanes\": \"" << opt.airplanes
     << "\",\n  \"ships\": \"" << opt.ships << "\",\n  \"objects\": " << total
     << ",\n  \"points\": " << opt.points << ",\n  \"samples\": {\"train\": " << sum.samples[0]
     << ", \"val\": " << sum.samples[1] << ", \"test\": " << sum.samples[2]
     << "},\n  \"train_label_counts\": {";
  for (int c = 0; c < kSegClassCount; ++c)
    js << (c ? ", " : "") << '"' << seg_class_name(c)
       << "\": " << sum.label_counts[static_cast<std::size_t>(c)];
  js << "}\n}\n";
  return sum;
}

}  // namespace echosight::seg
