// The headset's augmented view shows the simulated target where it is: the daemon scans the
// simulated tank and publishes; echosight-headset renders the view from a fixed viewer pose; the
// target's bright echoes must fall inside the box the true airplane surface projects to (computed
// here, independently of the headset's renderer, from the simulator's ground truth).
#include <gtest/gtest.h>
#include <signal.h>

#include <cmath>
#include <fstream>
#include <opencv2/imgproc.hpp>

#include "pipeline/imageio/opencv_io.h"
#include "pipeline/sim/scene.h"
#include "tests/dds/child_process.h"

using namespace echosight;
using namespace echosight::test;

namespace {

// Viewer 0.45 m above the tank floor at (0.26, 0.16), looking straight down (optical frame:
// z = -base z, x = base x, y = -base y, i.e. 180 degrees about x: quaternion (1, 0, 0, 0)).
constexpr double kCam[3] = {0.26, 0.16, 0.45};
constexpr int kW = 640, kH = 480;
constexpr double kFovDeg = 60.0;
// PLA echoes (reflectivity 1.0) against gravel (0.3): mean voxel intensity above this is target.
constexpr int kBrightIntensity = 215;

bool project(const Eigen::Vector3d& p, double* u, double* v) {
  const double x = p.x() - kCam[0], y = -(p.y() - kCam[1]), z = kCam[2] - p.z();
  if (z <= 0) return false;
  const double f = 0.5 * kW / std::tan(0.5 * kFovDeg * M_PI / 180.0);
  *u = f * x / z + 0.5 * kW;
  *v = f * y / z + 0.5 * kH;
  return true;
}

}  // namespace

TEST(HeadsetRender, TargetEchoesLieInsideTheTargetsProjectedBox) {
  const int domain = 15;
  const std::string dir = fresh_dir("render");
  const std::string cfg = dir + "/daemon.toml";
  std::ofstream(cfg) << "[dds]\nenabled = true\nmatch_wait_s = 20.0\ndomain_id = " << domain
                     << "\n";
  char pose[128];
  std::snprintf(pose, sizeof pose, "%g,%g,%g,1,0,0,0", kCam[0], kCam[1], kCam[2]);
  ChildProcess headset({ECHOSIGHT_HEADSET_PATH,
                        "--out",
                        dir + "/hs",
                        "--duration",
                        "120",
                        "--domain",
                        std::to_string(domain),
                        "--png-period",
                        "0",
                        "--viewer-pose",
                        pose,
                        "--layers",
                        "scene,frames",  // the intensities alone: no box, legend, completion
                        "--colour",
                        "intensity",
                        "--width",
                        std::to_string(kW),
                        "--height",
                        std::to_string(kH),
                        "--fov",
                        "60"},
                       dir + "/headset.log");
  ChildProcess daemon({ECHOSIGHTD_PATH, "--config", cfg, "--out", dir + "/d", "--duration",
                       ECHOSIGHT_SANITIZER_RUN ? "6" : "12", "--no-realtime", "-q"},
                      dir + "/daemon.log");
  ASSERT_EQ(daemon.wait(120), 0) << slurp(dir + "/daemon.log");
  sleep_s(1.0);
  headset.signal(SIGTERM);
  ASSERT_EQ(headset.wait(30), 0) << slurp(dir + "/headset.log");

  // The projected box of the true airplane surface (labels != 0), padded by the splat size.
  const Scene scene(SimConfig().scene, SimConfig().seed);
  double u0 = 1e9, v0 = 1e9, u1 = -1e9, v1 = -1e9;
  for (const TruthPoint& t : scene.sample_surface(0.002)) {
    double u, v;
    if (t.label == kLabelNone || !project(t.position, &u, &v)) continue;
    u0 = std::min(u0, u), v0 = std::min(v0, v), u1 = std::max(u1, u), v1 = std::max(v1, v);
  }
  ASSERT_LT(u0, u1);
  u0 -= 3, v0 -= 3, u1 += 3, v1 += 3;
  ASSERT_LT((u1 - u0) * (v1 - v0), 0.35 * kW * kH) << "the box must be a small part of the view";

  const cv::Mat img = imageio::imread(dir + "/hs/view_0000.png", cv::IMREAD_COLOR);
  ASSERT_FALSE(img.empty()) << "no view_0000.png";
  ASSERT_EQ(img.cols, kW);
  ASSERT_EQ(img.rows, kH);
  // Decode the intensity of each drawn pixel from the TURBO colour map the headset documents.
  cv::Mat lut(1, 256, CV_8UC1);
  for (int i = 0; i < 256; ++i) lut.at<std::uint8_t>(i) = static_cast<std::uint8_t>(i);
  cv::Mat turbo;
  cv::applyColorMap(lut, turbo, cv::COLORMAP_TURBO);
  int drawn = 0, bright = 0, bright_inside = 0;
  for (int y = 0; y < img.rows; ++y)
    for (int x = 0; x < img.cols; ++x) {
      const cv::Vec3b c = img.at<cv::Vec3b>(y, x);
      if (c == cv::Vec3b(0, 0, 0)) continue;
      ++drawn;
      int best = 0, best_d = 1 << 30;
      for (int i = 0; i < 256; ++i) {
        const cv::Vec3b t = turbo.at<cv::Vec3b>(0, i);
        const int d = (t[0] - c[0]) * (t[0] - c[0]) + (t[1] - c[1]) * (t[1] - c[1]) +
                      (t[2] - c[2]) * (t[2] - c[2]);
        if (d < best_d) best_d = d, best = i;
      }
      if (best < kBrightIntensity) continue;
      ++bright;
      if (x >= u0 && x <= u1 && y >= v0 && y <= v1) ++bright_inside;
    }
  std::printf("drawn %d, bright %d, inside the target's box %d; box u %.0f..%.0f v %.0f..%.0f\n",
              drawn, bright, bright_inside, u0, u1, v0, v1);
  EXPECT_GT(drawn, 20000) << "the scene is drawn";
  EXPECT_GT(bright, 500) << "the target's strong echoes are visible";
  EXPECT_GE(bright_inside, 0.9 * bright) << "and they lie where the target is";

  // The rest of the contract `echosight-headset --out DIR --duration S`: DIR/scene.ply (the
  // received scene, PLY with its vertex count) and DIR/latency.json (p50/p99/max).
  std::ifstream ply(dir + "/hs/scene.ply", std::ios::binary);
  ASSERT_TRUE(ply.good()) << "no scene.ply";
  std::string line, format;
  long vertices = -1;
  while (std::getline(ply, line) && line != "end_header") {
    if (line.rfind("format ", 0) == 0) format = line;
    if (line.rfind("element vertex ", 0) == 0) vertices = std::stol(line.substr(15));
  }
  EXPECT_EQ(line, "end_header");
  EXPECT_NE(format.find("binary_little_endian"), std::string::npos) << format;
  EXPECT_GT(vertices, 1000) << "the scene the headset kept";
  const std::string lat = slurp(dir + "/hs/latency.json");
  for (const char* key : {"\"p50_ms\"", "\"p99_ms\"", "\"max_ms\"", "\"segmentation\"",
                          "\"detected_objects\"", "\"completed_objects\""})
    EXPECT_NE(lat.find(key), std::string::npos) << key << " missing in latency.json: " << lat;
  EXPECT_EQ(json_number(lat, "malformed", "scene"), 0) << "the daemon's scenes pass the checks";
  EXPECT_EQ(json_number(lat, "malformed", "frame_points"), 0) << lat;
  EXPECT_TRUE(std::ifstream(dir + "/hs/completed.ply").good()) << "completed.ply is always written";
}
