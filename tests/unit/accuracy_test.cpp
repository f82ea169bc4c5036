// Accuracy benchmark (issue 3): the metrics on constructed clouds with known answers, the PLY
// reader on good and broken files, the scene list, and every benchmark scene run at reduced size
// (--quick) through the real echosightd, held to its thresholds.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>

#include "pipeline/eval/accuracy_benchmark.h"
#include "pipeline/eval/accuracy_metrics.h"
#include "pipeline/eval/ply_points.h"
#include "pipeline/eval/point_grid.h"
#include "pipeline/sim/truth.h"

using namespace echosight;

namespace {

// A 100 x 100 mm plane z = 0 sampled every 1 mm (label 0) plus a 20 x 20 mm patch (label 1).
std::vector<TruthPoint> plane_truth() {
  std::vector<TruthPoint> t;
  for (int i = 0; i < 100; ++i)
    for (int j = 0; j < 100; ++j) {
      TruthPoint p;
      p.position = Eigen::Vector3d(i * 1e-3, j * 1e-3, 0);
      p.label = (i < 20 && j < 20) ? 1 : 0;
      t.push_back(p);
    }
  return t;
}

std::string tmp(const std::string& name) {
  return (std::filesystem::temp_directory_path() / name).string();
}

}  // namespace

TEST(AccuracyMetrics, PointGridFindsTheTrueNearestNeighbour) {
  std::vector<Eigen::Vector3d> pts;
  for (int i = 0; i < 2000; ++i)
    pts.emplace_back(std::sin(i * 1.3) * 0.05, std::cos(i * 0.7) * 0.05, std::sin(i * 0.11) * 0.02);
  const PointGrid g(pts, 2e-3);
  for (int q = 0; q < 200; ++q) {
    const Eigen::Vector3d x(std::cos(q * 0.37) * 0.05, std::sin(q * 0.91) * 0.05, 0.001 * (q % 3));
    double best = 1e9;
    std::size_t bi = 0;
    for (std::size_t i = 0; i < pts.size(); ++i)
      if ((pts[i] - x).norm() < best) best = (pts[i] - x).norm(), bi = i;
    std::int64_t idx = -1;
    const double d = g.nearest(x, 0.05, &idx);
    if (best <= 0.05) {
      EXPECT_DOUBLE_EQ(d, best);
      EXPECT_EQ(idx, static_cast<std::int64_t>(bi));
    } else {
      EXPECT_TRUE(std::isinf(d));
    }
  }
}

TEST(AccuracyMetrics, KnownOffsetsAndHolesGiveKnownFigures) {
  const std::vector<TruthPoint> truth = plane_truth();
  // The cloud: the truth lifted 0.5 mm, except the columns i >= 90 (a 10 % hole), plus 100
  // outliers 5 mm up.
  EvalCloud c;
  for (const TruthPoint& t : truth) {
    if (t.position.x() >= 0.0895) continue;
    c.points.push_back(t.position + Eigen::Vector3d(0, 0, 0.5e-3));
    c.distance_to_truth_m.push_back(0.5e-3);
    c.label.push_back(t.label);
  }
  for (int k = 0; k < 100; ++k) {
    c.points.emplace_back(0.05, k * 1e-3, 5e-3);
    c.distance_to_truth_m.push_back(5e-3);
    c.label.push_back(0);
  }
  const AccuracyReport r = evaluate_accuracy(c, truth);
  const double n = 9000 + 100;
  EXPECT_NEAR(r.all.accuracy_mean_mm, (9000 * 0.5 + 100 * 5.0) / n, 1e-9);
  EXPECT_NEAR(r.all.accuracy_p95_mm, 0.5, 1e-9);  // the outliers are 1.1 %
  EXPECT_NEAR(r.all.precision_tau, 9000 / n, 1e-12);
  // Truth within 2 mm of the cloud: columns 0..89 and 90, 91 (1.0 / 2.0 mm sideways plus 0.5
  // up: 1.118 and 2.062 mm, so only column 90): 91 %.
  EXPECT_NEAR(r.all.completeness_tau, 0.91, 1e-12);
  const double p = 9000 / n, rc = 0.91;
  EXPECT_NEAR(r.all.fscore_tau, 2 * p * rc / (p + rc), 1e-12);
  // Chamfer: mean of the accuracy and of the truth -> cloud distances (0.5 mm for covered
  // columns, sqrt(d^2 + 0.25) mm for hole columns, capped at 10 mm).
  double s = 9000 * 0.5;
  for (int i = 90; i < 100; ++i) s += 100 * std::min(10.0, std::hypot(i - 89.0, 0.5));
  EXPECT_NEAR(r.all.completeness_mean_mm, s / 10000, 1e-6);
  EXPECT_NEAR(r.all.chamfer_l1_mm, 0.5 * (r.all.accuracy_mean_mm + s / 10000), 1e-6);
  // Groups: the label-1 patch (airplane body) is fully covered at 0.5 mm.
  ASSERT_EQ(r.groups.count("airplane"), 1u);
  EXPECT_NEAR(r.groups.at("airplane").accuracy_mean_mm, 0.5, 1e-9);
  EXPECT_NEAR(r.groups.at("airplane").completeness_tau, 1.0, 1e-12);
  EXPECT_EQ(r.groups.at("airplane").truth_points, 400u);
  EXPECT_EQ(r.groups.at("bed_walls").cloud_points, 9000u - 400u + 100u);
  EXPECT_NE(accuracy_json("x", true, 2e-3, r).find("\"completeness_2mm\": 0.91"),
            std::string::npos);
}

TEST(AccuracyMetrics, OutliersAreTheShareOfPointsBeyondFiveMillimetres) {
  const std::vector<TruthPoint> truth = plane_truth();
  // 1000 points on the surface (label 1 patch: 400 of them), 30 at exactly 5 mm (not outliers:
  // the rule is "more than"), 20 at 5.01 mm and 50 at 40 mm (floating echoes, label 0).
  EvalCloud c;
  auto add = [&](double d, int label, int n) {
    for (int k = 0; k < n; ++k) {
      c.points.emplace_back(0.001 * (k % 100), 0.001 * (k / 100), d);
      c.distance_to_truth_m.push_back(d);
      c.label.push_back(label);
    }
  };
  add(0.0, 1, 400);
  add(0.0, 0, 600);
  add(5e-3, 0, 30);
  add(5.01e-3, 0, 20);
  add(40e-3, 0, 50);
  const AccuracyReport r = evaluate_accuracy(c, truth);
  EXPECT_NEAR(r.all.outliers, 70.0 / 1100.0, 1e-12);
  EXPECT_NEAR(r.groups.at("airplane").outliers, 0.0, 1e-12);
  EXPECT_NEAR(r.groups.at("bed_walls").outliers, 70.0 / 700.0, 1e-12);
  // Another distance, another share; an empty cloud has none.
  AccuracyOptions o;
  o.outlier_m = 10e-3;
  EXPECT_NEAR(evaluate_accuracy(c, truth, o).all.outliers, 50.0 / 1100.0, 1e-12);
  EXPECT_EQ(evaluate_accuracy(EvalCloud{}, truth).all.outliers, 0.0);
  // metrics.json carries it overall and per group.
  const std::string json = accuracy_json("x", true, 2e-3, r);
  EXPECT_NE(json.find("\"outliers_5mm\": 0.0636"), std::string::npos) << json;
  EXPECT_NE(json.find("\"outliers_5mm\": 0.1"), std::string::npos) << json;
}

TEST(AccuracyMetrics, PlyReaderReadsTruthFilesAndRejectsBrokenOnes) {
  std::vector<TruthPoint> pts = plane_truth();
  pts.resize(50);
  const std::string p = tmp("es_acc_truth.ply");
  write_truth_ply(p, pts, "test");
  const std::vector<TruthPoint> back = read_ply_points(p);
  ASSERT_EQ(back.size(), pts.size());
  for (std::size_t i = 0; i < pts.size(); ++i) {
    EXPECT_NEAR((back[i].position - pts[i].position).norm(), 0.0, 1e-7);
    EXPECT_EQ(back[i].label, pts[i].label);
  }
  auto expect_error = [](const std::string& path, const std::string& text, const char* what) {
    std::ofstream(path, std::ios::binary) << text;
    try {
      read_ply_points(path);
      ADD_FAILURE() << "no error for " << what;
    } catch (const std::runtime_error& e) {
      EXPECT_NE(std::string(e.what()).find(path), std::string::npos) << e.what();
      EXPECT_NE(std::string(e.what()).find(what), std::string::npos) << e.what();
    }
  };
  const std::string b = tmp("es_acc_bad.ply");
  expect_error(b, "", "not a PLY");
  expect_error(b, "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nend_header\n1\n",
               "binary_little_endian");
  expect_error(b,
               "ply\nformat binary_little_endian 1.0\nelement vertex 3\nproperty float x\n"
               "property float y\nproperty float z\nend_header\nabcd",
               "truncated");
  expect_error(b,
               "ply\nformat binary_little_endian 1.0\nelement vertex 0\nproperty float x\n"
               "end_header\n",
               "no x, y, z");
  expect_error(tmp("es_acc_missing.ply"), "ply\n", "no end_header");
  EXPECT_THROW(read_ply_points("/nonexistent/x.ply"), std::runtime_error);
}

TEST(AccuracyBenchmark, SceneListHasTheNamedScenesAndTheirFiles) {
  const char* need[] = {"clean", "turbid", "buried", "tilt_only", "fast_offset"};
  for (const char* n : need) {
    ASSERT_NE(find_accuracy_scene(n), nullptr) << n;
    EXPECT_TRUE(std::filesystem::exists(std::string(ECHOSIGHT_SOURCE_DIR) +
                                        "/pipeline/eval/scenes/" + n + ".toml"))
        << n;
  }
  int in_table = 0;
  for (const AccuracyScene& s : accuracy_scenes()) {
    in_table += s.in_table;
    EXPECT_TRUE(std::filesystem::exists(std::string(ECHOSIGHT_SOURCE_DIR) +
                                        "/pipeline/eval/scenes/" + s.name + ".toml"))
        << s.name;
  }
  EXPECT_GE(in_table, 5);
  EXPECT_FALSE(find_accuracy_scene("tuning")->in_table)
      << "the tuning scene stays out of the table";
  EXPECT_EQ(find_accuracy_scene("nope"), nullptr);
}

// Every scene, reduced size, through the real daemon, against its thresholds.
class AccuracyScenes : public ::testing::TestWithParam<std::string> {};

TEST_P(AccuracyScenes, QuickRunMeetsItsThresholds) {
  const AccuracyScene* s = find_accuracy_scene(GetParam());
  ASSERT_NE(s, nullptr);
  if (ECHOSIGHT_SANITIZER_RUN)
    GTEST_SKIP() << "figures of whole scans, held in the plain build; under the sanitizers the "
                    "metrics run in AccuracyMetrics.*";
  AccuracyRunOptions o;
  o.out_dir = tmp("es_acc_" + s->name);
  o.scenes_dir = std::string(ECHOSIGHT_SOURCE_DIR) + "/pipeline/eval/scenes";
  o.echosightd = ECHOSIGHTD_PATH;
  o.quick = true;
  const AccuracyRun r = run_accuracy_scene(*s, o);
  const AccuracyMetrics& m = r.report.all;
  std::printf(
      "[ %s quick ] mean %.3f mm, p95 %.3f mm, completeness %.3f, Chamfer %.3f mm, F %.3f, "
      "outliers %.4f, %llu points\n",
      s->name.c_str(), m.accuracy_mean_mm, m.accuracy_p95_mm, m.completeness_tau, m.chamfer_l1_mm,
      m.fscore_tau, m.outliers, static_cast<unsigned long long>(m.cloud_points));
  EXPECT_GT(m.cloud_points, 1000u);
  EXPECT_LE(m.accuracy_mean_mm, s->quick_max_mean_mm);
  EXPECT_GE(m.completeness_tau, s->quick_min_completeness);
  EXPECT_LE(m.outliers, s->quick_max_outliers);
  EXPECT_TRUE(std::filesystem::exists(r.metrics_path));
  EXPECT_GT(std::filesystem::file_size(r.figure_path), 10000u);
  std::ifstream f(r.metrics_path);
  const std::string json((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
  for (const char* k : {"accuracy_mean_mm", "accuracy_p95_mm", "completeness_2mm", "chamfer_l1_mm",
                        "fscore_2mm", "outliers_5mm", "\"objects\"", "\"bed_walls\""})
    EXPECT_NE(json.find(k), std::string::npos) << k;
  // The truth is the tank at the end of the scan: in 'changing' it holds no airplane, and what
  // the map still has of it is scored against the bed.
  EXPECT_EQ(json.find("\"airplane\"") != std::string::npos, s->name != "changing") << json;
}

INSTANTIATE_TEST_SUITE_P(Quick, AccuracyScenes,
                         ::testing::Values("clean", "turbid", "buried", "tilt_only", "fast_offset",
                                           "fast_offset_calibrated", "freehand", "eseries_drops",
                                           "tuning", "particles", "particles_bubbles_fish",
                                           "changing"),
                         [](const auto& info) { return info.param; });
