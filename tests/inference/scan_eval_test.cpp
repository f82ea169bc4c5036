// Segmentation scored on a simulated scan (inference/eval/scan_eval.h): echosightd's quick
// simulated run, its voxels labelled from truth_surface.ply, segmented with the shipped weights;
// the region of interest; the echosight-eval-seg --scan contract; missing and broken files.
#include "inference/eval/scan_eval.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "inference/seg_classes.h"
#include "pipeline/eval/ply_points.h"
#include "pipeline/sim/truth.h"

using namespace echosight::seg;
namespace fs = std::filesystem;

namespace {
const std::string kShippedWeights =
    std::string(ECHOSIGHT_SOURCE_DIR) + "/inference/weights/pointnet_seg_cpu.esw";
}  // namespace

// One simulated run serves every check (each run of the daemon costs seconds, more under
// the sanitizers).
TEST(ScanEval, SimulatedScanIsLabelledFromTruthSegmentedAndCropped) {
  if (ECHOSIGHT_SANITIZER_RUN)
    GTEST_SKIP() << "starts a tool, and the sanitizer builds build no tools (docs/testing.md)";
  const fs::path dir = fs::temp_directory_path() / ("es_scan_eval_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  std::ofstream(dir / "cfg.toml") << "[sim]\npreset = \"quick\"\n";
  const std::string run = std::string(ECHOSIGHTD_PATH) + " --config " +
                          (dir / "cfg.toml").string() + " --fast -q --out " +
                          (dir / "run").string() + " > " + (dir / "log.txt").string() + " 2>&1";
  ASSERT_EQ(std::system(run.c_str()), 0) << run;

  ScanEvalOptions o;
  o.scan_dir = (dir / "run").string();
  const ScanEvaluation r = evaluate_scan(kShippedWeights, o);
  ASSERT_EQ(r.seg.error, "");
  EXPECT_GT(r.cloud_voxels, 1000u);
  EXPECT_EQ(r.region_voxels, r.cloud_voxels) << "no region given: the whole cloud";
  EXPECT_EQ(r.seg.confusion.total(), r.region_voxels);
  // The truth labelling: the cloud lies on the simulated surfaces (same frame, same units), so
  // nearly every voxel has a truth sample within 2 mm, and the airplane's parts are all there.
  EXPECT_LT(r.beyond_truth_radius, r.region_voxels / 50);
  for (const SegClass c : {SegClass::kNone, SegClass::kBody, SegClass::kWing, SegClass::kTail})
    EXPECT_GT(r.seg.confusion.truth_count(static_cast<int>(c)), 100u)
        << seg_class_name(static_cast<int>(c));
  EXPECT_EQ(r.seg.confusion.truth_count(static_cast<int>(SegClass::kHull)), 0u) << "no ship";
  // The shipped network on it: labelling everything 'none' would give a class mean of 0.2.
  EXPECT_GT(r.seg.confusion.class_mean(), 0.6);
  EXPECT_GT(r.seg.confusion.overall(), 0.6);

  // A region of interest crops: the cloud's lower half in x has fewer voxels, but some; a box
  // below the tank floor has none, which is an error.
  double x_lo = 1e9, x_hi = -1e9;
  for (const echosight::TruthPoint& p : echosight::read_ply_points(o.scan_dir + "/cloud.ply")) {
    x_lo = std::min(x_lo, p.position.x());
    x_hi = std::max(x_hi, p.position.x());
  }
  ScanEvalOptions half = o;
  half.roi_min_m[0] = half.roi_min_m[1] = half.roi_min_m[2] = -1;
  half.roi_max_m[1] = half.roi_max_m[2] = 1;
  half.roi_max_m[0] = 0.5 * (x_lo + x_hi);
  const ScanEvaluation h = evaluate_scan(kShippedWeights, half);
  ASSERT_EQ(h.seg.error, "");
  EXPECT_GT(h.region_voxels, 0u);
  EXPECT_LT(h.region_voxels, r.region_voxels);
  ScanEvalOptions below = half;
  below.roi_max_m[0] = 1;
  below.roi_max_m[2] = -0.5;
  EXPECT_NE(evaluate_scan(kShippedWeights, below)
                .seg.error.find("no voxel inside the region of interest"),
            std::string::npos);

  // The echosight-eval-seg --scan contract.
  const fs::path out = dir / "eval";
  const std::string cmd = std::string(ECHOSIGHT_EVAL_TOOL) + " --weights " + kShippedWeights +
                          " --scan " + o.scan_dir + " --out " + out.string() + " > " +
                          (dir / "eval.log").string() + " 2>&1";
  ASSERT_EQ(std::system(cmd.c_str()), 0) << cmd;
  std::ifstream f(out / "metrics.json");
  std::stringstream s;
  s << f.rdbuf();
  const std::string js = s.str();
  for (const char* key : {"\"source\": \"scan\"", "\"region_voxels\"", "\"class_mean_accuracy\"",
                          "\"overall_accuracy\"", "\"miou\"", "\"wing\""})
    EXPECT_NE(js.find(key), std::string::npos) << key << " in " << js;
  EXPECT_TRUE(fs::exists(out / "COMMAND.txt"));
  fs::remove_all(dir);
}

TEST(ScanEval, MissingOrBrokenFilesAreNamed) {
  const fs::path d = fs::temp_directory_path() / ("es_scan_eval_bad_" + std::to_string(::getpid()));
  fs::remove_all(d);
  fs::create_directories(d);
  std::vector<echosight::TruthPoint> pts(50);
  for (std::size_t i = 0; i < pts.size(); ++i) {
    pts[i].position = Eigen::Vector3d(0.001 * double(i), 0.0, 0.02);
    pts[i].label = 1;
  }
  echosight::write_truth_ply((d / "cloud.ply").string(), pts, "test cloud");
  ScanEvalOptions o;
  o.scan_dir = d.string();
  ScanEvaluation r = evaluate_scan(kShippedWeights, o);
  EXPECT_NE(r.seg.error.find("truth_surface.ply"), std::string::npos) << r.seg.error;
  std::ofstream(d / "truth_surface.ply") << "ply\nformat ascii 1.0\nend_header\n";
  r = evaluate_scan(kShippedWeights, o);
  EXPECT_NE(r.seg.error.find("truth_surface.ply"), std::string::npos) << r.seg.error;
  echosight::write_truth_ply((d / "truth_surface.ply").string(), pts, "test truth");
  r = evaluate_scan(kShippedWeights, o);
  EXPECT_EQ(r.seg.error, "") << "a tiny but valid scan is scored";
  EXPECT_EQ(r.seg.confusion.truth_count(static_cast<int>(SegClass::kBody)), 50u);
  r = evaluate_scan(d.string() + "/no_such_weights.esw", o);
  EXPECT_NE(r.seg.error.find("no_such_weights.esw"), std::string::npos) << r.seg.error;
  fs::remove_all(d);
}

TEST(ScanEval, FunnelIsSuperstructureAndUnknownPartsAreNone) {
  EXPECT_EQ(seg_class_of_part(8), static_cast<int>(SegClass::kSuperstructure));
  EXPECT_EQ(seg_class_of_part(2), static_cast<int>(SegClass::kWing));
  EXPECT_EQ(seg_class_of_part(200), static_cast<int>(SegClass::kNone));
}
