// Training clouds from the scan path (issue #26 item 2): the dataset's meshes written as PLY for
// the simulator (mesh_export.h, --export-meshes), a scan folder cropped, labelled and sampled
// (scan_samples.h) on a made-up scan whose answer is known, and the whole path through the
// real tools: echosight-seg-dataset --export-meshes, scripts/scan-dataset (echosightd's
// simulated scans), echosight-seg-dataset --from-scans.
#include "inference/dataset/scan_samples.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <set>

#include "inference/dataset/dataset_file.h"
#include "inference/dataset/dataset_generator.h"
#include "inference/dataset/mesh_export.h"
#include "inference/dataset/mesh_file.h"
#include "inference/dataset/procedural_shapes.h"
#include "inference/seg_classes.h"
#include "pipeline/sim/scene_objects.h"
#include "pipeline/sim/truth.h"

using namespace echosight::seg;
namespace fs = std::filesystem;

namespace {
fs::path scan_test_dir(const std::string& name) {
  fs::path p = fs::temp_directory_path() / ("es_scansamples_" + name + std::to_string(::getpid()));
  fs::remove_all(p);
  fs::create_directories(p);
  return p;
}

// A made-up scan: a 10 cm x 4 cm x 3 cm box (wing) with its corner at (0.2505, 0.1805) on a bed
// at z = 0; truth every 1 mm on the box's top and sides and on the bed around it; voxels every
// 2 mm on the box's top and every 5 mm on the bed (1 m x 0.2 m), off the crop's edges. Integer
// grids: the counts below are exact.
constexpr double kBoxX0 = 0.2505, kBoxY0 = 0.1805, kBoxTop = 0.03;
bool on_box_footprint(double x, double y) {
  return x >= kBoxX0 && x <= kBoxX0 + 0.1 && y >= kBoxY0 && y <= kBoxY0 + 0.04;
}
void write_made_up_scan(const fs::path& dir) {
  std::vector<echosight::TruthPoint> truth, voxels;
  auto add = [](std::vector<echosight::TruthPoint>* v, double x, double y, double z, int label) {
    echosight::TruthPoint t;
    t.position = {x, y, z};
    t.label = static_cast<std::uint8_t>(label);
    v->push_back(t);
  };
  for (int i = 0; i <= 100; ++i)
    for (int j = 0; j <= 40; ++j)
      add(&truth, kBoxX0 + 0.001 * i, kBoxY0 + 0.001 * j, kBoxTop, echosight::kLabelWing);
  for (int i = 0; i <= 100; ++i)
    for (int k = 0; k < 30; ++k) {
      add(&truth, kBoxX0 + 0.001 * i, kBoxY0, 0.001 * k, echosight::kLabelWing);
      add(&truth, kBoxX0 + 0.001 * i, kBoxY0 + 0.04, 0.001 * k, echosight::kLabelWing);
    }
  for (int i = 0; i <= 1000; ++i)
    for (int j = 0; j <= 200; ++j)
      if (!on_box_footprint(0.001 * i, 0.1 + 0.001 * j))
        add(&truth, 0.001 * i, 0.1 + 0.001 * j, 0, 0);
  for (int i = 0; i <= 50; ++i)
    for (int j = 0; j <= 20; ++j)
      add(&voxels, kBoxX0 + 0.002 * i, kBoxY0 + 0.002 * j, kBoxTop + 0.0005, 0);
  for (int i = 0; i <= 200; ++i)
    for (int j = 0; j <= 40; ++j)
      if (!on_box_footprint(0.005 * i, 0.1 + 0.005 * j))
        add(&voxels, 0.005 * i, 0.1 + 0.005 * j, 0.0005, 0);
  add(&voxels, 0.3, 0.2, 0.2, 0);  // a floating echo above the object: outside the crop
  fs::create_directories(dir);
  echosight::write_truth_ply((dir / "truth_surface.ply").string(), truth, "truth_surface");
  echosight::write_truth_ply((dir / "cloud.ply").string(), voxels, "cloud");
}
}  // namespace

TEST(MeshExport, WrittenPlyLoadsBackWithItsLabels) {
  const fs::path dir = scan_test_dir("export");
  DatasetRng rng(5);
  const LabelledMesh m = random_airplane(rng, 0.004f);
  ASSERT_EQ(write_labelled_ply(m, (dir / "a.ply").string()), "");
  const MeshFileLoad l = load_labelled_mesh_file((dir / "a.ply").string());
  ASSERT_EQ(l.error, "");
  ASSERT_EQ(l.mesh.vertices.size(), m.vertices.size());
  ASSERT_EQ(l.mesh.faces.size(), m.faces.size());
  EXPECT_EQ(l.mesh.face_labels, m.face_labels);
  EXPECT_EQ(l.mesh.faces, m.faces);
  EXPECT_EQ(l.mesh.vertices[7], m.vertices[7]);
  LabelledMesh bad = m;
  bad.face_labels.pop_back();
  EXPECT_NE(write_labelled_ply(bad, (dir / "b.ply").string()).find("b.ply: "), std::string::npos);
  EXPECT_NE(write_labelled_ply(m, (dir / "no/such/c.ply").string()).find("cannot open"),
            std::string::npos);
  fs::remove_all(dir);
}

TEST(MeshExport, GeneratorListsEveryObjectWithItsSplit) {
  const fs::path dir = scan_test_dir("gen");
  DatasetOptions o;
  o.out_dir = (dir / "data").string();
  o.mesh_dir = (dir / "meshes").string();
  o.objects = 6;
  o.points = 128;
  o.seed = 3;
  ASSERT_EQ(generate_dataset(o, nullptr).error, "");
  std::ifstream csv(dir / "meshes" / "objects.csv");
  std::string line;
  std::getline(csv, line);
  EXPECT_EQ(line, "id,family,split,file");
  const std::vector<std::uint8_t> split = split_objects(6, 3);
  const char* names[] = {"train", "val", "test"};
  for (std::size_t id = 0; id < 6; ++id) {
    ASSERT_TRUE(std::getline(csv, line));
    char file[32];
    std::snprintf(file, sizeof file, "object_%05zu.ply", id);
    EXPECT_EQ(line, std::to_string(id) + "," + std::to_string(id % 2) + "," + names[split[id]] +
                        "," + file);
    EXPECT_EQ(load_labelled_mesh_file((dir / "meshes" / file).string()).error, "");
  }
  EXPECT_FALSE(std::getline(csv, line));
  fs::remove_all(dir);
}

TEST(ScanSamples, MadeUpScanIsCroppedLabelledAndSampled) {
  const fs::path dir = scan_test_dir("crop");
  write_made_up_scan(dir / "s");
  ScanCropOptions o;
  o.points = 256;
  DatasetRng rng(1);
  const ScanCrop c = crop_scan((dir / "s").string(), o, rng);
  ASSERT_EQ(c.error, "");
  // Crop: the box's footprint + 1 cm each side (5 % of 10 cm is below the 1 cm floor), so
  // x in [0.2405, 0.3605] and y in [0.1705, 0.2305]: 24 x 12 bed voxels, less the 20 x 8 under
  // the box, and the box's 51 x 21. The floating echo at 20 cm is above the box + margin.
  const std::size_t box = 51 * 21, bed = 24 * 12 - 20 * 8;
  EXPECT_EQ(c.crop_voxels, box + bed);
  EXPECT_EQ(c.beyond_truth_radius, 0u);
  ASSERT_EQ(c.cloud.labels.size(), 256u);
  ASSERT_EQ(c.cloud.xyz.size(), 3 * 256u);
  std::size_t wing = 0;
  for (std::size_t i = 0; i < 256; ++i) {
    const float z = c.cloud.xyz[3 * i + 2] * c.cloud.scale + c.cloud.centre[2];
    const int want = z > 0.02f ? int(SegClass::kWing) : int(SegClass::kNone);
    EXPECT_EQ(c.cloud.labels[i], want) << i;
    wing += c.cloud.labels[i] == int(SegClass::kWing);
  }
  EXPECT_GT(wing, 30u);
  // Normalised into the unit sphere, as the network was trained.
  for (float v : c.cloud.xyz) EXPECT_LE(std::abs(v), 1.0f + 1e-5f);

  o.points = 100000;
  DatasetRng rng2(1);
  EXPECT_NE(crop_scan((dir / "s").string(), o, rng2).error.find("fewer than 100000 points"),
            std::string::npos);
  EXPECT_NE(crop_scan((dir / "none").string(), o, rng2).error.find("none/cloud.ply"),
            std::string::npos);
  // A scan of the bed alone has no object to crop to.
  std::vector<echosight::TruthPoint> bed_only(3);
  echosight::write_truth_ply((dir / "s" / "truth_surface.ply").string(), bed_only, "bed");
  EXPECT_NE(crop_scan((dir / "s").string(), o, rng2).error.find("no labelled object sample"),
            std::string::npos);
  fs::remove_all(dir);
}

TEST(ScanSamples, ObjectsCsvErrorsNameTheLine) {
  const fs::path dir = scan_test_dir("csv");
  ScanDatasetOptions o;
  o.scans_dir = dir.string();
  o.out_dir = (dir / "out").string();
  auto run_with = [&](const std::string& text) {
    std::ofstream(dir / "objects.csv") << text;
    return generate_scan_dataset(o, nullptr).error;
  };
  EXPECT_NE(run_with("").find("objects.csv:1: not the objects.csv header"), std::string::npos);
  EXPECT_NE(run_with("id,family,split,file\n0,0,dev,object_00000.ply\n")
                .find("objects.csv:2: split 'dev'"),
            std::string::npos);
  EXPECT_NE(run_with("id,family,split,file\nx,0,train,a.ply\n").find("objects.csv:2: id"),
            std::string::npos);
  EXPECT_NE(run_with("id,family,split,file\n0,0,train,a.stl\n").find("not a .ply"),
            std::string::npos);
  EXPECT_NE(
      run_with("id,family,split,file\n0,0,train,object_00000.ply\n").find("object_00000/cloud.ply"),
      std::string::npos)
      << "a missing scan is an error";
  fs::remove_all(dir);
}

// The real path: meshes out of the generator, scanned by echosightd's simulator, cropped into a
// dataset that reads back.
TEST(ScanSamples, ToolsTurnSimulatedScansIntoADataset) {
  if (ECHOSIGHT_SANITIZER_RUN)
    GTEST_SKIP() << "starts the tools, and the sanitizer builds build no tools (docs/testing.md)";
  const fs::path dir = scan_test_dir("tools");
  const std::string quiet = " > " + (dir / "log.txt").string() + " 2>&1";
  std::string cmd = std::string(ECHOSIGHT_DATASET_TOOL) + " --out " + (dir / "data").string() +
                    " --export-meshes " + (dir / "meshes").string() +
                    " --count 4 --points 128 --seed 2" + quiet;
  ASSERT_EQ(std::system(cmd.c_str()), 0) << cmd;
  const std::string build = fs::path(ECHOSIGHTD_PATH).parent_path().string();
  const std::vector<std::uint8_t> split = split_objects(4, 2);
  const char* names[] = {"train", "val", "test"};
  const std::string wanted = names[split[0]];  // object 0's split: at least one scan
  cmd = std::string(ECHOSIGHT_SOURCE_DIR) + "/scripts/scan-dataset " + (dir / "meshes").string() +
        " " + (dir / "scans").string() + " --split " + wanted + " --jobs 2 --build " + build +
        quiet;
  ASSERT_EQ(std::system(cmd.c_str()), 0) << cmd;
  std::size_t scanned = 0;
  for (std::size_t id = 0; id < 4; ++id) {
    char name[32];
    std::snprintf(name, sizeof name, "object_%05zu", id);
    const bool there = fs::exists(dir / "scans" / name / "cloud.ply");
    EXPECT_EQ(there, names[split[id]] == wanted) << name;
    scanned += there;
  }
  cmd = std::string(ECHOSIGHT_DATASET_TOOL) + " --from-scans " + (dir / "scans").string() +
        " --out " + (dir / "scan-data").string() + " --points 512" + quiet;
  ASSERT_EQ(std::system(cmd.c_str()), 0) << cmd;
  const Split s = static_cast<Split>(split[0]);
  const DatasetRead r = read_dataset((dir / "scan-data" / split_file_name(s)).string());
  ASSERT_EQ(r.error, "");
  ASSERT_EQ(r.samples.size(), scanned);
  std::set<int> classes;
  for (const DatasetSample& d : r.samples) {
    EXPECT_EQ(d.variant, static_cast<std::uint8_t>(SceneVariant::kScan));
    EXPECT_EQ(split[d.object_id], split[0]);
    EXPECT_EQ(d.labels.size(), 512u);
    for (std::uint8_t l : d.labels) classes.insert(l);
  }
  // The object's parts and the bed are in the clouds.
  EXPECT_TRUE(classes.count(int(SegClass::kNone)));
  EXPECT_GE(classes.size(), 3u);
  fs::remove_all(dir);
}
