// Procedural shapes, augmentations, the dataset file and its generator CLI.
#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <set>

#include "inference/dataset/augment.h"
#include "inference/dataset/dataset_file.h"
#include "inference/dataset/dataset_generator.h"
#include "inference/dataset/mesh_file.h"
#include "inference/dataset/procedural_shapes.h"
#include "inference/dataset/scene.h"
#include "inference/seg_classes.h"

using namespace echosight::seg;
namespace fs = std::filesystem;

namespace {
std::set<int> labels_of(const LabelledMesh& m) {
  return {m.face_labels.begin(), m.face_labels.end()};
}
fs::path temp_dir(const std::string& name) {
  fs::path p = fs::temp_directory_path() / ("echosight_" + name + std::to_string(::getpid()));
  fs::remove_all(p);
  fs::create_directories(p);
  return p;
}
}  // namespace

TEST(SegClasses, NamesRoundTrip) {
  for (int c = 0; c < kSegClassCount; ++c) EXPECT_EQ(seg_class_from_name(seg_class_name(c)), c);
  EXPECT_EQ(seg_class_from_name("Fuselage"), int(SegClass::kBody));
  EXPECT_EQ(seg_class_from_name("propeller"), -1);
}

TEST(ProceduralShapes, AirplaneHasItsFourPartsAndRestsOnTheGround) {
  DatasetRng rng(1);
  for (int i = 0; i < 5; ++i) {
    const LabelledMesh m = random_airplane(rng, 0.004f);
    EXPECT_EQ(check_mesh(m), "");
    EXPECT_EQ(labels_of(m), (std::set<int>{1, 2, 3, 4}));
    float zmin = 1e9f;
    for (const auto& v : m.vertices) zmin = std::min(zmin, v.z());
    EXPECT_NEAR(zmin, 0, 1e-6);
    EXPECT_GT(m.faces.size(), 2000u);
  }
}

TEST(ProceduralShapes, ShipHasHullDeckSuperstructureAndVaries) {
  DatasetRng rng(2);
  const LabelledMesh a = random_ship(rng, 0.004f), b = random_ship(rng, 0.004f);
  EXPECT_EQ(check_mesh(a), "");
  EXPECT_EQ(labels_of(a), (std::set<int>{5, 6, 7}));
  EXPECT_NE(a.vertices.size() == b.vertices.size() && a.vertices[10] == b.vertices[10], true);
}

TEST(Augment, SliceKeepsOneHalfAndBuryDropsTheBottom) {
  LabelledCloud c;
  for (int i = 0; i < 100; ++i) c.push({float(i) / 100.0f, 0, float(i) / 100.0f}, 1);
  EXPECT_EQ(keep_half_space(c, {0.5f, 0, 0}, {1, 0, 0}).size(), 50u);
  const LabelledCloud b = bury(c, 0.3f);
  EXPECT_EQ(b.size(), 70u);
  EXPECT_NEAR(b.points.front().z(), 0.0f, 1e-6);
}

TEST(Augment, VisibilityKeepsTheNearSurfaceOnly) {
  // Two parallel sheets under a viewpoint above: only the upper one is seen.
  LabelledCloud c;
  for (int x = -20; x <= 20; ++x)
    for (int y = -20; y <= 20; ++y) {
      c.push({0.001f * float(x), 0.001f * float(y), 0.0f}, 0);
      c.push({0.001f * float(x), 0.001f * float(y), 0.02f}, 1);
    }
  const LabelledCloud v = keep_visible_from(c, {0, 0, 1}, {0, 0, 0}, 0.002f, 0.005f);
  ASSERT_GT(v.size(), 0u);
  for (auto l : v.labels) EXPECT_EQ(l, 1);
}

TEST(Scene, VariantsSampleToFixedSizeNormalisedClouds) {
  DatasetRng rng(5);
  const LabelledMesh plane = random_airplane(rng, 0.004f);
  for (SceneVariant v : {SceneVariant::kComplete, SceneVariant::kSliced, SceneVariant::kOneSide,
                         SceneVariant::kBuried}) {
    const LabelledCloud scene = make_scene(plane, v, rng);
    SampledCloud s;
    ASSERT_TRUE(sample_cloud(scene, 1024, rng, &s)) << scene_variant_name(v) << " " << scene.size();
    ASSERT_EQ(s.labels.size(), 1024u);
    float r = 0;
    for (std::size_t i = 0; i < 1024; ++i)
      r = std::max(r, std::hypot(s.xyz[3 * i], s.xyz[3 * i + 1], s.xyz[3 * i + 2]));
    EXPECT_NEAR(r, 1.0f, 1e-5);
    const std::set<int> l(s.labels.begin(), s.labels.end());
    EXPECT_TRUE(l.count(0)) << "seabed / noise present";
    EXPECT_TRUE(l.count(1)) << "body present in " << scene_variant_name(v);
  }
}

TEST(Splits, SixtyTenThirtyByObjectAndSeeded) {
  const auto a = split_objects(1000, 9), b = split_objects(1000, 9), c = split_objects(1000, 10);
  EXPECT_EQ(a, b);
  EXPECT_NE(a, c);
  EXPECT_EQ(std::count(a.begin(), a.end(), 0), 600);
  EXPECT_EQ(std::count(a.begin(), a.end(), 1), 100);
  EXPECT_EQ(std::count(a.begin(), a.end(), 2), 300);
}

TEST(DatasetFile, GeneratorWritesReadableSplitsAndRefusesCorruptFiles) {
  const fs::path dir = temp_dir("segds");
  DatasetOptions o;
  o.out_dir = dir.string();
  o.seed = 3;
  o.objects = 10;
  o.points = 256;
  o.command_line = "test";
  const DatasetSummary s = generate_dataset(o, nullptr);
  ASSERT_EQ(s.error, "");
  EXPECT_EQ(s.samples[0] + s.samples[1] + s.samples[2], 40u);
  const DatasetRead tr = read_dataset((dir / "train.esseg").string());
  ASSERT_EQ(tr.error, "");
  EXPECT_EQ(tr.samples.size(), s.samples[0]);
  EXPECT_EQ(tr.header.points, 256u);
  EXPECT_EQ(tr.samples[0].labels.size(), 256u);
  EXPECT_TRUE(fs::exists(dir / "COMMAND.txt"));
  // Same seed, same bytes.
  const fs::path dir2 = temp_dir("segds2");
  o.out_dir = dir2.string();
  ASSERT_EQ(generate_dataset(o, nullptr).error, "");
  const auto bytes = [](const fs::path& p) {
    std::ifstream in(p, std::ios::binary);
    return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  };
  EXPECT_EQ(bytes(dir / "test.esseg"), bytes(dir2 / "test.esseg"));
  // Corruptions.
  std::string good = bytes(dir / "val.esseg");
  const auto write = [&](const std::string& data) {
    std::ofstream(dir / "bad.esseg", std::ios::binary) << data;
    return read_dataset((dir / "bad.esseg").string()).error;
  };
  EXPECT_NE(write(good.substr(0, good.size() - 10)).find("truncated"), std::string::npos);
  std::string flipped = good;
  flipped[100] ^= 1;
  EXPECT_NE(write(flipped).find("checksum"), std::string::npos);
  std::string magic = good;
  magic[0] = 'X';
  EXPECT_NE(write(magic).find("magic"), std::string::npos);
  fs::remove_all(dir);
  fs::remove_all(dir2);
}

TEST(DatasetTool, HelpAndASmallRun) {
  EXPECT_EQ(std::system((std::string(ECHOSIGHT_DATASET_TOOL) + " --help > /dev/null").c_str()), 0);
  const fs::path dir = temp_dir("segtool");
  const std::string cmd = std::string(ECHOSIGHT_DATASET_TOOL) + " --out " + dir.string() +
                          " --seed 4 --count 3 --points 128 2>/dev/null >/dev/null";
  ASSERT_EQ(std::system(cmd.c_str()), 0);
  EXPECT_EQ(read_dataset((dir / "train.esseg").string()).error, "");
  std::ifstream c(dir / "COMMAND.txt");
  std::string line;
  std::getline(c, line);
  EXPECT_NE(line.find("--seed 4 --count 3"), std::string::npos);
  fs::remove_all(dir);
}

// docs/segmentation.md "Adding a labelled model collection": `--count 0 --mesh FILE...` makes a
// dataset of the collection alone, four scenes per model in its split, family 2, the labels of
// the files' groups.
TEST(DatasetTool, ALabelledCollectionAloneMakesADatasetOfItsModels) {
  const fs::path dir = temp_dir("collection");
  std::string meshes;
  for (int m = 0; m < 10; ++m) {
    // A 0.3 m "body" slab with a 0.5 m "wing" plate across it, a little longer for each model.
    const double l = 0.3 + 0.02 * m;
    const fs::path f = dir / ("model_" + std::to_string(m) + ".obj");
    std::ofstream(f) << "v 0 -0.03 0\nv " << l << " -0.03 0\nv " << l << " 0.03 0\nv 0 0.03 0\n"
                     << "v 0 -0.03 0.06\nv " << l << " -0.03 0.06\nv " << l << " 0.03 0.06\n"
                     << "v 0 0.03 0.06\nv 0.1 -0.25 0.03\nv 0.2 -0.25 0.03\nv 0.2 0.25 0.03\n"
                     << "v 0.1 0.25 0.03\ng body\nf 1 2 3 4\nf 5 8 7 6\nf 1 5 6 2\n"
                     << "f 2 6 7 3\nf 3 7 8 4\nf 4 8 5 1\ng wing\nf 9 10 11 12\n";
    meshes += " --mesh " + f.string();
  }
  const std::string cmd = std::string(ECHOSIGHT_DATASET_TOOL) + " --count 0" + meshes +
                          " --points 64 --seed 3 --out " + (dir / "data").string() +
                          " > /dev/null 2>&1";
  ASSERT_EQ(std::system(cmd.c_str()), 0);
  std::size_t samples = 0, wing = 0;
  std::set<std::uint32_t> objects;
  std::uint32_t last = ~0u;
  for (Split f : {Split::kTrain, Split::kVal, Split::kTest}) {
    const DatasetRead r = read_dataset((dir / "data" / split_file_name(f)).string());
    ASSERT_EQ(r.error, "") << split_file_name(f);
    for (const DatasetSample& c : r.samples) {
      EXPECT_EQ(c.family, 2) << "a loaded mesh";
      if (c.object_id != last) {
        EXPECT_TRUE(objects.insert(c.object_id).second)
            << "an object's scenes lie together, in one split";
      }
      last = c.object_id;
      wing += static_cast<std::size_t>(
          std::count(c.labels.begin(), c.labels.end(), std::uint8_t(SegClass::kWing)));
      ++samples;
    }
  }
  EXPECT_EQ(objects.size(), 10u);
  EXPECT_EQ(samples, 10u * 4);  // complete, sliced, one-side, buried
  EXPECT_GT(wing, 0u) << "the group names are the labels";
  fs::remove_all(dir);
}

TEST(MeshFile, LoadsGroupsAsLabelsAndNamesBadLines) {
  const fs::path dir = temp_dir("obj");
  std::ofstream(dir / "m.obj") << "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\ng wing\nf 1 2 3\n"
                                  "usemtl hull\nf 1/1 3/2 4/3 2/4\n";
  const MeshFileLoad l = load_labelled_mesh_file((dir / "m.obj").string());
  ASSERT_EQ(l.error, "");
  ASSERT_EQ(l.mesh.faces.size(), 3u);
  EXPECT_EQ(l.mesh.face_labels[0], int(SegClass::kWing));
  EXPECT_EQ(l.mesh.face_labels[2], int(SegClass::kHull));
  EXPECT_EQ(face_centroids(l.mesh).size(), 3u);
  std::ofstream(dir / "bad.obj") << "v 0 0 0\nv 1 0 0\nf 1 2 9\n";
  EXPECT_NE(load_labelled_mesh_file((dir / "bad.obj").string()).error.find("bad.obj:3"),
            std::string::npos);
  // PLY with a label property; funnel (the simulator's 8) is superstructure here.
  std::ofstream(dir / "m.ply") << "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\n"
                                  "property float y\nproperty float z\nelement face 1\n"
                                  "property list uchar int vertex_indices\nproperty uchar label\n"
                                  "end_header\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2 8\n";
  const MeshFileLoad p = load_labelled_mesh_file((dir / "m.ply").string());
  ASSERT_EQ(p.error, "");
  EXPECT_EQ(p.mesh.face_labels[0], int(SegClass::kSuperstructure));
  // A part in millimetres (20 units across) would be laid on a 20 m bed of 4 mm cells: refused.
  std::ofstream(dir / "mm.obj") << "v 0 0 0\nv 20 0 0\nv 0 20 0\ng wing\nf 1 2 3\n";
  const std::string e = load_labelled_mesh_file((dir / "mm.obj").string()).error;
  EXPECT_NE(e.find("mm.obj: 20 m across"), std::string::npos) << e;
  EXPECT_NE(e.find("scale a file in millimetres by 0.001"), std::string::npos) << e;
  fs::remove_all(dir);
}

// echosight-train-seg --data A --data B: the splits of several folders joined.
TEST(DatasetFile, SeveralFoldersJoinTheirSplitsIfTheyAgree) {
  const fs::path dir = temp_dir("join");
  auto make = [&](const std::string& name, std::uint64_t seed, std::size_t points) {
    DatasetOptions o;
    o.out_dir = (dir / name).string();
    o.objects = 5;
    o.points = points;
    o.seed = seed;
    EXPECT_EQ(generate_dataset(o, nullptr).error, "");
    return o.out_dir;
  };
  const std::string a = make("a", 1, 64), b = make("b", 2, 64), c = make("c", 3, 32);
  const DatasetRead ra = read_dataset(a + "/train.esseg"), rb = read_dataset(b + "/train.esseg");
  const DatasetRead j = read_datasets({a, b}, Split::kTrain);
  ASSERT_EQ(j.error, "");
  ASSERT_EQ(j.samples.size(), ra.samples.size() + rb.samples.size());
  EXPECT_EQ(j.header.sample_count, j.samples.size());
  EXPECT_EQ(j.header.points, 64u);
  EXPECT_EQ(j.samples.front().xyz, ra.samples.front().xyz);
  EXPECT_EQ(j.samples.back().xyz, rb.samples.back().xyz);
  EXPECT_EQ(read_datasets({a}, Split::kVal).samples.size(),
            read_dataset(a + "/val.esseg").samples.size());
  const std::string e = read_datasets({a, c}, Split::kTrain).error;
  EXPECT_NE(e.find(c + "/train.esseg: 8 classes, 32 points per cloud"), std::string::npos) << e;
  EXPECT_NE(
      read_datasets({a, (dir / "none").string()}, Split::kTrain).error.find("none/train.esseg"),
      std::string::npos);
  EXPECT_NE(read_datasets({}, Split::kTrain).error.find("no dataset folder"), std::string::npos);
  fs::remove_all(dir);
}
