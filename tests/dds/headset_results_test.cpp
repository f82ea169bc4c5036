// echosight-headset against the daemon's result topics over DDS (a stand-in publisher,
// tests/dds/headset_test_publisher.h): it takes the labelled scene, the segmentation, the object
// of interest and the completed object; counts and skips corrupt samples of each; reports
// capture -> receipt latency per result topic in latency.json; writes completed.ply; and its
// --out PNG shows the part colours, the legend, the object highlighted and the inferred
// surface unlike the measured one.
#include <gtest/gtest.h>
#include <signal.h>

#include <cmath>
#include <fstream>
#include <limits>

#include "pipeline/headset/label_palette.h"
#include "pipeline/imageio/opencv_io.h"
#include "tests/dds/child_process.h"
#include "tests/dds/headset_test_publisher.h"

using namespace echosight;
using namespace echosight::test;

namespace headset_results_test {

int count(const cv::Mat& img, cv::Vec3b c, cv::Rect r) {
  r &= cv::Rect(0, 0, img.cols, img.rows);
  int n = 0;
  for (int y = r.y; y < r.y + r.height; ++y)
    for (int x = r.x; x < r.x + r.width; ++x) n += img.at<cv::Vec3b>(y, x) == c;
  return n;
}
int non_black(const cv::Mat& img, cv::Rect r) {
  r &= cv::Rect(0, 0, img.cols, img.rows);
  int n = 0;
  for (int y = r.y; y < r.y + r.height; ++y)
    for (int x = r.x; x < r.x + r.width; ++x) n += img.at<cv::Vec3b>(y, x) != cv::Vec3b(0, 0, 0);
  return n;
}
// The 3 cm patch at base (x, y) in the test view, in pixels.
cv::Rect patch_rect(double x, double y) { return cv::Rect(test_u(x) - 16, test_v(y) - 16, 33, 33); }

TEST(HeadsetResults, CorruptSamplesAreCountedAndSkippedAndTheGoodOnesDrawn) {
  const int domain = 22;
  const std::string dir = fresh_dir("headset_results");
  ChildProcess headset({ECHOSIGHT_HEADSET_PATH, "--out", dir + "/hs", "--duration", "120",
                        "--domain", std::to_string(domain), "--png-period", "0", "--viewer-pose",
                        kTestViewerPose, "--hide-probe"},
                       dir + "/headset.log");
  ResultsPublisher pub(domain);
  ASSERT_TRUE(pub.wait_matched(30)) << slurp(dir + "/headset.log");

  // Corrupt samples first, each kind a few times (the headset takes every 50 ms; its reader
  // keeps the newest only, so one sample alone could be overwritten before a take).
  for (int i = 0; i < 3; ++i) {
    TestSamples bad = make_test_samples(dds::realtime_ns());
    bad.scene->data.resize(bad.scene->data.size() - 5);  // truncated
    const float nan = std::numeric_limits<float>::quiet_NaN();
    std::memcpy(bad.segmentation->data.data(), &nan, 4);  // a NaN x
    bad.detected.objects[0].extent.y = -0.1;              // a negative box
    bad.completed.clouds[0]->msg.point_step = 12;  // too small for its label and measured fields
    ASSERT_TRUE(publish(pub, bad));
    sleep_s(0.3);
  }
  // Then the good ones, stamped 250 ms ago: the latency the headset reports is receipt minus
  // the stamp, so at least that.
  TestSamples good = make_test_samples(dds::realtime_ns() - 250'000'000);
  ASSERT_TRUE(publish(pub, good));
  sleep_s(2.0);
  headset.signal(SIGTERM);
  ASSERT_EQ(headset.wait(30), 0) << slurp(dir + "/headset.log");

  const std::string lat = slurp(dir + "/hs/latency.json");
  std::printf("%s", lat.c_str());
  for (const char* topic : {"scene", "segmentation", "detected_objects", "completed_objects"}) {
    SCOPED_TRACE(topic);
    EXPECT_EQ(json_number(lat, "received", topic), 1) << "only the good sample is taken";
    EXPECT_GE(json_number(lat, "malformed", topic), 1) << "the corrupt ones are counted";
    EXPECT_LE(json_number(lat, "malformed", topic), 3);
    EXPECT_GE(json_number(lat, "p50_ms", topic), 250.0) << "capture -> receipt";
  }
  EXPECT_EQ(json_number(lat, "points", "segmentation"), 4 * kTestPatchSide * kTestPatchSide);
  EXPECT_EQ(json_number(lat, "objects", "detected_objects"), 1);
  EXPECT_EQ(json_number(lat, "points", "completed_objects"), kTestCompletedPoints);
  EXPECT_EQ(json_number(lat, "inferred", "completed_objects"), kTestInferredPoints);

  // completed.ply: the object as received.
  std::ifstream ply(dir + "/hs/completed.ply", std::ios::binary);
  ASSERT_TRUE(ply.good()) << "no completed.ply";
  std::string line;
  long vertices = -1;
  while (std::getline(ply, line) && line != "end_header")
    if (line.rfind("element vertex ", 0) == 0) vertices = std::stol(line.substr(15));
  EXPECT_EQ(vertices, static_cast<long>(kTestCompletedPoints));

  // The view: each part in its colour (the unknown label in the unknown colour), the measured
  // completion solid, the inferred one never the solid colour but drawn, the 'none' voxels
  // outside the object dimmed, and a legend swatch per class drawn.
  const cv::Mat img = imageio::imread(dir + "/hs/view_0000.png", cv::IMREAD_COLOR);
  ASSERT_FALSE(img.empty()) << "no view_0000.png";
  for (const TestPatch& p : kTestScenePatches)
    EXPECT_GT(count(img, headset::label_colour(p.label), patch_rect(p.x, p.y)), 700)
        << headset::label_name(p.label);
  const cv::Vec3b engine = headset::label_colour(4);
  EXPECT_GT(count(img, engine, patch_rect(kTestMeasured.x, kTestMeasured.y)), 700);
  const cv::Rect inferred = patch_rect(kTestInferred.x, kTestInferred.y);
  EXPECT_EQ(count(img, engine, inferred), 0);
  EXPECT_GT(non_black(img, inferred), 700);
  const cv::Vec3b none = headset::label_colour(0);
  const cv::Vec3b dim(static_cast<std::uint8_t>(none[0] * 0.35),
                      static_cast<std::uint8_t>(none[1] * 0.35),
                      static_cast<std::uint8_t>(none[2] * 0.35));
  EXPECT_GT(count(img, dim, patch_rect(-0.12, 0.0)), 700) << "outside the object: dimmed";
  for (std::uint32_t l : {1u, 2u, 3u, 4u, 42u})
    EXPECT_EQ(count(img, headset::label_colour(l), cv::Rect(0, 0, 200, 200)), 144)
        << "legend swatch of " << headset::label_name(l);
}

}  // namespace headset_results_test
