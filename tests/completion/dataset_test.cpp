// Training pairs, the completion dataset file and generator, and the two tools.
#include <gtest/gtest.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <sstream>

#include "inference/completion/back_projection.h"
#include "inference/completion/completion_dataset.h"
#include "inference/completion/completion_dataset_file.h"
#include "inference/completion/completion_eval.h"
#include "inference/completion/point_grid.h"
#include "inference/dataset/procedural_shapes.h"

namespace echosight::completion {
namespace {

namespace fs = std::filesystem;

fs::path scratch(const std::string& name) {
  const fs::path p = fs::temp_directory_path() / ("echosight_completion_" + name);
  fs::remove_all(p);
  fs::create_directories(p);
  return p;
}

std::string slurp(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

int run(const std::string& cmd) { return std::system((cmd + " > /dev/null 2>&1").c_str()); }

TEST(TrainingPairs, InputIsNormalisedSparseAndOnTheTruthSurface) {
  const ViewRig rig(64, 64);
  for (int family = 0; family < 2; ++family) {
    seg::DatasetRng rng(5 + family);
    const seg::LabelledMesh mesh =
        family ? seg::random_ship(rng, 0.004f) : seg::random_airplane(rng, 0.004f);
    const PairResult r = make_training_pair(mesh, 800, rig, PairOptions{}, rng);
    ASSERT_TRUE(r.error.empty()) << r.error;
    const TrainingPair& p = r.pair;
    ASSERT_EQ(p.input.size(), 800u);
    Eigen::Vector3f lo = p.input[0], hi = p.input[0];
    for (const auto& x : p.input) {
      lo = lo.cwiseMin(x);
      hi = hi.cwiseMax(x);
    }
    EXPECT_LT((0.5f * (lo + hi)).norm(), 1e-5f);
    EXPECT_NEAR(0.5f * (hi - lo).norm(), 0.5f, 1e-5f);
    EXPECT_GT(p.scale, 0.05f);  // metres: objects are 0.15 - 0.30 m
    const std::size_t fg = p.truth.foreground_count();
    std::printf("family %d: truth %zu foreground pixels of %zu, %zu hits dropped\n", family, fg,
                p.truth.pixel_count(), p.truth_dropped);
    // Thin airframes fill little of a view that must also hold the missing part (measured at
    // 64 x 64: airplane 2.7 %, ship 7.6 %).
    EXPECT_GT(fg, p.truth.pixel_count() / 80);
    EXPECT_LT(p.truth_dropped, fg / 10);
    // Most input points lie near the truth's surface points (sliced + shifted + sampled from
    // it; the rest are on parts no camera sees).
    BackProjectOptions raw;
    raw.erosion = 0;
    raw.sor_k = 0;
    raw.on_ray = false;
    raw.view_consistency = false;
    const PointGrid truth(back_project(p.truth, raw));
    std::size_t near = 0;
    for (const auto& x : p.input) near += truth.nearest(x) < 0.04f * 0.04f ? 1 : 0;
    EXPECT_GT(near, 700u) << "family " << family;
  }
}

TEST(TrainingPairs, TooFewPointsIsAnError) {
  seg::DatasetRng rng(1);
  const seg::LabelledMesh mesh = seg::random_ship(rng, 0.004f);
  PairOptions o;
  o.dense_points = 50;  // 16 top-up rounds of 50 cannot reach 2500
  const PairResult r = make_training_pair(mesh, 2500, ViewRig(16, 16), o, rng);
  EXPECT_NE(r.error.find("2500 wanted"), std::string::npos) << r.error;
}

CompletionDatasetOptions small(const fs::path& dir, std::uint64_t seed) {
  CompletionDatasetOptions o;
  o.out_dir = dir.string();
  o.seed = seed;
  o.objects = 10;
  o.image_size = 32;
  o.pair.dense_points = 6000;
  return o;
}

TEST(CompletionDataset, WritesReadsAndIsDeterministic) {
  const fs::path a = scratch("det_a"), b = scratch("det_b"), c = scratch("det_c");
  const CompletionDatasetSummary sa = generate_completion_dataset(small(a, 3), {});
  ASSERT_TRUE(sa.error.empty()) << sa.error;
  EXPECT_EQ(sa.samples[0] + sa.samples[1] + sa.samples[2], 20u);  // 10 objects x 2 sizes
  EXPECT_EQ(sa.samples[2], 6u);                                   // 3 test objects
  ASSERT_TRUE(generate_completion_dataset(small(b, 3), {}).error.empty());
  ASSERT_TRUE(generate_completion_dataset(small(c, 4), {}).error.empty());
  EXPECT_EQ(slurp(a / "train.escmp"), slurp(b / "train.escmp"));
  EXPECT_NE(slurp(a / "train.escmp"), slurp(c / "train.escmp"));

  const CompletionRead r = read_completion_dataset((a / "test.escmp").string());
  ASSERT_TRUE(r.error.empty()) << r.error;
  EXPECT_EQ(r.header.height, 32u);
  EXPECT_EQ(r.header.split, 2u);
  ASSERT_EQ(r.samples.size(), 6u);
  EXPECT_EQ(r.samples[0].input_points(), 800u);
  EXPECT_EQ(r.samples[1].input_points(), 2500u);
  EXPECT_EQ(r.samples[0].object_id, r.samples[1].object_id);

  // The stored truth equals a fresh pair of the same object within the u16 quantisation.
  CompletionDatasetOptions o = small(a, 3);
  seg::DatasetRng rng(completion_object_seed(3, r.samples[0].object_id));
  std::uint8_t family = 0;
  const seg::LabelledMesh mesh = dataset_object(o, r.samples[0].object_id, rng, &family);
  EXPECT_EQ(family, r.samples[0].family);
  const PairResult p = make_training_pair(mesh, 800, ViewRig(32, 32), o.pair, rng);
  ASSERT_EQ(p.pair.truth.data.size(), r.samples[0].truth.data.size());
  float worst = 0;
  for (std::size_t i = 0; i < p.pair.truth.data.size(); ++i)
    worst = std::max(worst, std::abs(p.pair.truth.data[i] - r.samples[0].truth.data[i]));
  EXPECT_LE(worst, 0.5f / 65535.0f + 1e-7f);
  EXPECT_EQ(r.samples[0].input[5], p.pair.input[1].z());
}

// Issue #26: the airplanes of a layout mix (airplane_layouts.h); the classic generator by default.
TEST(CompletionDataset, TakesAnAirplaneMixAndRefusesAnUnknownOne) {
  const fs::path a = scratch("mix_a"), b = scratch("mix_b");
  CompletionDatasetOptions o = small(a, 3);
  EXPECT_EQ(o.airplanes, "classic");
  o.airplanes = "unseen";
  const CompletionDatasetSummary s = generate_completion_dataset(o, {});
  ASSERT_TRUE(s.error.empty()) << s.error;
  EXPECT_EQ(s.samples[0] + s.samples[1] + s.samples[2], 20u);
  ASSERT_TRUE(generate_completion_dataset(small(b, 3), {}).error.empty());
  EXPECT_NE(slurp(a / "train.escmp"), slurp(b / "train.escmp")) << "other airplanes";
  // The object of a stored sample is the mix's airplane of its seed.
  const CompletionRead r = read_completion_dataset((a / "train.escmp").string());
  ASSERT_TRUE(r.error.empty()) << r.error;
  std::string error;
  const seg::AirplaneMix* mix = seg::airplane_mix_option("unseen", &error);
  ASSERT_NE(mix, nullptr) << error;
  for (const auto& sample : r.samples) {
    if (sample.family != 0) continue;
    seg::DatasetRng x(completion_object_seed(3, sample.object_id)),
        y(completion_object_seed(3, sample.object_id));
    std::uint8_t family = 9;
    const seg::LabelledMesh m = dataset_object(o, sample.object_id, x, &family, mix);
    EXPECT_EQ(family, 0);
    EXPECT_EQ(m.vertices.size(), seg::procedural_airplane(y, o.edge, mix).vertices.size());
    break;
  }
  o.airplanes = "jumbo";
  EXPECT_NE(generate_completion_dataset(o, {}).error.find("jumbo"), std::string::npos);
}

TEST(CompletionDataset, RefusesCorruptTruncatedAndForeignFiles) {
  const fs::path d = scratch("corrupt");
  ASSERT_TRUE(generate_completion_dataset(small(d, 1), {}).error.empty());
  const std::string good = slurp(d / "val.escmp");
  auto write = [&](const std::string& bytes) {
    std::ofstream(d / "bad.escmp", std::ios::binary) << bytes;
    return read_completion_dataset((d / "bad.escmp").string()).error;
  };
  std::string flipped = good;
  flipped[good.size() / 2] ^= 0x40;
  EXPECT_NE(write(flipped).find("checksum"), std::string::npos);
  EXPECT_NE(write(good.substr(0, 30)).find("truncated"), std::string::npos);
  std::string magic = good;
  magic[0] = 'X';
  EXPECT_NE(write(magic).find("bad magic"), std::string::npos);
  EXPECT_NE(read_completion_dataset((d / "missing.escmp").string()).error.find("cannot open"),
            std::string::npos);
}

TEST(CompletionDataset, MeshFilesThroughTheSimulatorsLoader) {
  const fs::path d = scratch("mesh");
  // A 0.2 x 0.1 x 0.05 m box as OBJ (the loader also reads STL and PLY: pipeline/sim tests).
  std::ofstream obj(d / "box.obj");
  for (int i = 0; i < 8; ++i)
    obj << "v " << 0.2 * (i & 1) << " " << 0.1 * ((i >> 1) & 1) << " " << 0.05 * (i >> 2) << "\n";
  obj << "f 1 3 4 2\nf 5 6 8 7\nf 1 2 6 5\nf 3 7 8 4\nf 1 5 7 3\nf 2 4 8 6\n";
  obj.close();
  const MeshLoadResult m = load_completion_mesh((d / "box.obj").string());
  ASSERT_EQ(m.error, "");
  EXPECT_EQ(m.mesh.faces.size(), 12u);
  CompletionDatasetOptions o = small(d / "data", 1);
  o.objects = 0;
  o.meshes = {m.mesh, m.mesh, m.mesh, m.mesh, m.mesh};
  const CompletionDatasetSummary s = generate_completion_dataset(o, {});
  ASSERT_EQ(s.error, "");
  EXPECT_EQ(s.samples[0] + s.samples[1] + s.samples[2], 10u);
  const CompletionRead r = read_completion_dataset((d / "data" / "train.escmp").string());
  ASSERT_EQ(r.error, "");
  ASSERT_FALSE(r.samples.empty());
  EXPECT_EQ(r.samples[0].family, 2);
  EXPECT_GT(r.samples[0].truth.foreground_count(), 100u);
  std::ofstream(d / "bad.obj") << "v 0 0 0\nf 1 2 3\n";
  EXPECT_NE(load_completion_mesh((d / "bad.obj").string()).error.find("bad.obj"),
            std::string::npos);
}

TEST(CompletionTools, HelpDatasetAndBaselineEvaluation) {
  EXPECT_EQ(run(std::string(ECHOSIGHT_COMPLETION_DATASET_TOOL) + " --help"), 0);
  EXPECT_EQ(run(std::string(ECHOSIGHT_EVAL_COMPLETION_TOOL) + " --help"), 0);
  const fs::path d = scratch("tools");
  ASSERT_EQ(run(std::string(ECHOSIGHT_COMPLETION_DATASET_TOOL) + " --out " + (d / "data").string() +
                " --count 10 --size 32 --seed 2 --quiet"),
            0);
  EXPECT_TRUE(fs::exists(d / "data" / "dataset.json"));
  EXPECT_TRUE(fs::exists(d / "data" / "COMMAND.txt"));
  ASSERT_EQ(run(std::string(ECHOSIGHT_EVAL_COMPLETION_TOOL) + " --baselines-only --out " +
                (d / "eval").string() + " --data " + (d / "data").string() + " --quiet"),
            0);
  const std::string js = slurp(d / "eval" / "metrics.json");
  for (const char* key : {"\"input\"", "\"mirror_symmetry\"", "\"test_set\"", "\"cd_l1\"",
                          "\"cd_l2\"", "\"fscore_1pct\"", "\"objects\"", "\"800\"", "\"2500\""})
    EXPECT_NE(js.find(key), std::string::npos) << key << "\n" << js;
  EXPECT_NE(js.find("\"split\": \"test\""), std::string::npos) << js;
  EXPECT_TRUE(fs::exists(d / "eval" / "views.png"));
  // The validation split, for choosing settings: 1 of the 10 objects, 2 samples.
  ASSERT_EQ(
      run(std::string(ECHOSIGHT_EVAL_COMPLETION_TOOL) + " --baselines-only --out " +
          (d / "eval-val").string() + " --data " + (d / "data").string() + " --split val --quiet"),
      0);
  const std::string jv = slurp(d / "eval-val" / "metrics.json");
  EXPECT_NE(jv.find("\"split\": \"val\""), std::string::npos) << jv;
  EXPECT_NE(jv.find("\"samples\": 2,"), std::string::npos) << jv;
  // A split other than val / test, or val of a generated (test-only) dataset, is refused.
  EXPECT_NE(run(std::string(ECHOSIGHT_EVAL_COMPLETION_TOOL) + " --baselines-only --out " +
                (d / "e4").string() + " --data " + (d / "data").string() + " --split train"),
            0);
  EXPECT_NE(run(std::string(ECHOSIGHT_EVAL_COMPLETION_TOOL) + " --baselines-only --out " +
                (d / "e5").string() + " --count 2 --size 32 --split val"),
            0);
  // Back-projection options out of range are refused before anything runs.
  for (const char* bad : {" --threshold -0.1", " --erosion -1", " --sor-k 1000"})
    EXPECT_NE(run(std::string(ECHOSIGHT_EVAL_COMPLETION_TOOL) + " --baselines-only --out " +
                  (d / "e3").string() + " --data " + (d / "data").string() + bad),
              0)
        << bad;
  // Without --baselines-only a weight file is required, and (no kernel yet) refused.
  EXPECT_NE(run(std::string(ECHOSIGHT_EVAL_COMPLETION_TOOL) + " --out " + (d / "e2").string() +
                " --data " + (d / "data").string()),
            0);
}

}  // namespace
}  // namespace echosight::completion
