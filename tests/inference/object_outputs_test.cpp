// The object of interest a run leaves in --out (issue #23): object.ply, object_completed.ply
// and objects.json from a hand-made record, and from the default daemon run on the quick
// simulated scan with the shipped weights.
#include "pipeline/apps/object_outputs.h"

#include <gtest/gtest.h>

#include <cstring>
#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>

#include "pipeline/eval/ply_points.h"
#include "tests/unit/shell.h"
#include "tests/unit/test_scans.h"

using namespace echosight;
namespace fs = std::filesystem;

namespace {

std::string slurp(const fs::path& p) {
  std::ifstream f(p, std::ios::binary);
  std::stringstream s;
  s << f.rdbuf();
  return s.str();
}

struct CompletedRecord {
  float x, y, z;
  std::uint32_t label;
  std::uint8_t measured;
};

// object_completed.ply's records (x y z float, label uint, measured uchar: 17 bytes).
std::vector<CompletedRecord> read_completed(const fs::path& p) {
  const std::string s = slurp(p);
  const auto h = s.find("end_header\n");
  EXPECT_NE(h, std::string::npos);
  EXPECT_NE(s.find("property uchar measured\n"), std::string::npos);
  const long n = std::stol(s.substr(s.find("element vertex ") + 15));
  EXPECT_EQ(s.size() - (h + 11), static_cast<std::size_t>(n) * 17);
  std::vector<CompletedRecord> r(static_cast<std::size_t>(n));
  for (long i = 0; i < n; ++i) {
    const char* b = s.data() + h + 11 + 17 * i;
    CompletedRecord& c = r[static_cast<std::size_t>(i)];
    std::memcpy(&c.x, b, 4), std::memcpy(&c.y, b + 4, 4), std::memcpy(&c.z, b + 8, 4);
    std::memcpy(&c.label, b + 12, 4);
    c.measured = static_cast<std::uint8_t>(b[16]);
  }
  return r;
}

}  // namespace

TEST(ObjectOutputs, FilesFromTheLastSegmentationAndCompletion) {
  LatestResults latest(16, 16);
  // Six region points: two of the bed (0), an object of body, body, wing, tail.
  const float xyz[] = {0, 0, 0, 1, 1, 1, 0.1f, 0, 0, 0.2f, 0, 0, 0.1f, 0.3f, 0, 0.1f, 0, 0.05f};
  const std::uint8_t labels[] = {0, 0, 1, 1, 2, 3};
  const std::uint64_t keys[] = {1, 2, 3, 4, 5, 6};
  SegmentedObject ob;
  ob.id = 1, ob.label = 1, ob.score = 1, ob.points = 4;
  SegmentationMsg m;
  m.cycle = 7, m.t_capture_ns = 3'000'000'000, m.count = 6, m.xyz = xyz, m.labels = labels;
  m.keys = keys, m.objects = &ob, m.object_count = 1;
  latest.publish_segmentation(m);
  // The completion: two of the measured points back and two inferred ones.
  const float cxyz[] = {0.1f, 0, 0, 0.1f, -0.3f, 0, 0.2f, 0, 0, 0.1f, 0, -0.05f};
  const std::uint8_t clabels[] = {1, 2, 1, 3}, measured[] = {1, 0, 1, 0};
  CompletedObjectMsg c;
  c.cycle = 7, c.t_capture_ns = 3'000'000'000, c.id = 1, c.label = 1, c.input_points = 4;
  c.count = 4, c.xyz = cxyz, c.labels = clabels, c.measured = measured;
  latest.publish_completion(c);

  const fs::path dir = fs::temp_directory_path() / "es_object_outputs";
  fs::remove_all(dir);
  fs::create_directories(dir);
  ObjectOutputOptions o;
  o.t_start_ns = 1'000'000'000;
  const std::string js = write_object_outputs(latest, dir.string(), o);
  EXPECT_EQ(js, slurp(dir / "objects.json"));

  const std::vector<TruthPoint> object = read_ply_points((dir / "object.ply").string());
  ASSERT_EQ(object.size(), 4u) << "the bed's points are not the object";
  EXPECT_EQ(object[0].label, 1);
  EXPECT_EQ(object[2].label, 2);
  EXPECT_EQ(object[3].label, 3);
  EXPECT_FLOAT_EQ(static_cast<float>(object[1].position.x()), 0.2f);

  const std::vector<CompletedRecord> done = read_completed(dir / "object_completed.ply");
  ASSERT_EQ(done.size(), 6u) << "the 4 measured object points and the 2 inferred";
  int inferred = 0;
  for (const CompletedRecord& r : done) inferred += r.measured == 0;
  EXPECT_EQ(inferred, 2);
  EXPECT_EQ(done[4].measured, 0);
  EXPECT_FLOAT_EQ(done[4].y, -0.3f);
  EXPECT_EQ(done[4].label, 2u);
  EXPECT_EQ(done[5].label, 3u);

  for (const char* k :
       {"\"class\": \"airplane\"", "\"label_name\": \"body\"", "\"points\": 4",
        "\"parts\": {\"body\": 2, \"wing\": 1, \"tail\": 1}", "\"bbox_min_m\": [0.10000, 0.00000",
        "\"bbox_max_m\": [0.20000, 0.30000, 0.05000]", "\"first_detected\": {\"cycle\": 7",
        "\"s_since_start\": 2.000", "\"measured\": 4, \"inferred\": 2", "\"truth\": null"})
    EXPECT_NE(js.find(k), std::string::npos) << k << " not in\n" << js;
}

TEST(ObjectOutputs, WithoutACompletionOrAnObject) {
  const fs::path dir = fs::temp_directory_path() / "es_object_outputs_none";
  fs::remove_all(dir);
  fs::create_directories(dir);
  LatestResults latest(4, 4);
  std::string js = write_object_outputs(latest, dir.string(), {});
  EXPECT_NE(js.find("\"objects\": []"), std::string::npos) << js;
  EXPECT_TRUE(read_ply_points((dir / "object.ply").string()).empty());
  EXPECT_FALSE(fs::exists(dir / "object_completed.ply"));
  // A segmentation with an object but no completion yet.
  const float xyz[] = {0, 0, 0, 0.1f, 0, 0};
  const std::uint8_t labels[] = {4, 4};
  SegmentedObject ob;
  ob.id = 1, ob.label = 4, ob.points = 2;
  SegmentationMsg m;
  m.count = 2, m.xyz = xyz, m.labels = labels, m.objects = &ob, m.object_count = 1;
  latest.publish_segmentation(m);
  js = write_object_outputs(latest, dir.string(), {});
  EXPECT_NE(js.find("\"completion\": null"), std::string::npos) << js;
  EXPECT_NE(js.find("\"parts\": {\"engine\": 2}"), std::string::npos) << js;
  EXPECT_FALSE(fs::exists(dir / "object_completed.ply"));
  // An unwritable folder is named.
  EXPECT_THROW(write_object_outputs(latest, "/nonexistent/dir", {}), std::runtime_error);
}

// The README's first command, shortened to the quick scan: with no weights named the daemon
// labels the map and cuts out and completes the airplane with the shipped weights, and scores
// the completion against the simulator's truth. The budgets are raised so that the last cycle
// (on the final map) and its completion run whatever the machine's speed (under the
// sanitizers a completion takes longer than the default 0.5 s budget and would be skipped).
TEST(ObjectOutputs, TheDefaultRunWritesTheLabelledAndCompletedObject) {
  const fs::path dir = fs::temp_directory_path() / "es_object_default_run";
  fs::remove_all(dir);
  const fs::path cfg = fs::temp_directory_path() / "es_object_quick.toml";
  std::ofstream(cfg) << test::quick_scan_toml("", test::kSanitizerPassLengthScaleForTheObject)
                     << "[inference]\nbudget_s = 600\n"
                     << "[inference.completion]\nbudget_s = 600\n";
  const auto r = test::run_shell(std::string(ECHOSIGHTD_PATH) + " --config " + cfg.string() +
                                 " --fast -q --out " + dir.string());
  ASSERT_EQ(r.code, 0) << r.output;
  const std::vector<TruthPoint> cloud = read_ply_points((dir / "cloud.ply").string());
  std::size_t labelled = 0;
  for (const TruthPoint& p : cloud) labelled += p.label != 0;
  EXPECT_GT(labelled, cloud.size() / 20) << "the airplane's voxels are labelled";
  EXPECT_LT(labelled, cloud.size()) << "the gravel bed is not";
  const std::vector<TruthPoint> object = read_ply_points((dir / "object.ply").string());
  std::set<int> parts;
  for (const TruthPoint& p : object) parts.insert(p.label);
  EXPECT_GE(parts.size(), 3u) << "several part labels";
  EXPECT_EQ(parts.count(0), 0u);
  const std::vector<CompletedRecord> done = read_completed(dir / "object_completed.ply");
  std::size_t inferred = 0;
  for (const CompletedRecord& c : done) inferred += c.measured == 0;
  EXPECT_EQ(done.size() - inferred, object.size()) << "every measured object point";
  EXPECT_GT(inferred, 0u);
  const std::string js = slurp(dir / "objects.json");
  for (const char* k : {"\"class\": \"airplane\"", "\"completed\": {\"cd_l1_mm\": ",
                        "\"measured_only\": {\"cd_l1_mm\": ", "\"fscore_1pct\": "})
    EXPECT_NE(js.find(k), std::string::npos) << k << " not in\n" << js;
  EXPECT_NE(r.output.find("object_completed.ply, objects.json"), std::string::npos) << r.output;
}
