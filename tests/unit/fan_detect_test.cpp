// fan-detect on the real Ultrasonix curvilinear recording and on fans drawn with known geometry.
#include "pipeline/tools/fan_detect.h"

#include <gtest/gtest.h>

#include <cmath>
#include <opencv2/imgproc.hpp>
#include <random>
#include <string>
#include <vector>

#include "pipeline/geometry/angles.h"
#include "pipeline/sources/mha_sequence.h"
#include "tests/unit/plus_test_data.h"

namespace echosight {
namespace {

using test::kUltrasonix;

std::vector<cv::Mat> read_frames(const std::string& path) {
  MhaSequence seq(path);
  std::vector<cv::Mat> frames;
  for (std::size_t i = 0; i < seq.frame_count(); ++i) {
    cv::Mat f(seq.height(), seq.width(), CV_8UC1);
    EXPECT_TRUE(seq.read_next_frame(f.data)) << seq.error();
    frames.push_back(f);
  }
  return frames;
}

// Agreement of the fan's mask with a content mask (nonzero = content).
struct Agreement {
  double coverage, precision;
};
Agreement agreement(const FanGeometry& fan, const cv::Mat& content) {
  std::size_t both = 0, in_fan = 0, in_content = 0;
  for (int y = 0; y < content.rows; ++y)
    for (int x = 0; x < content.cols; ++x) {
      const bool c = content.at<std::uint8_t>(y, x) != 0, f = fan.contains(x, y);
      both += c && f;
      in_fan += f;
      in_content += c;
    }
  return {static_cast<double>(both) / in_content, static_cast<double>(both) / in_fan};
}

// Reference geometry of the Ultrasonix fan, measured independently of fan_detect (a throwaway
// script over the raw bytes, per column, not per edge pixel, and with plain least squares):
// - the first content row (max over the 5 frames > 0) of columns 20..320 and 500..800, minus
//   half a pixel, fitted by y = a + b x: left y = 130.068 - 0.268008 x, right
//   y = -89.421 + 0.267989 x (max residual 0.50 px: the pixel staircase); they meet at
//   (409.50, 20.32), sides at -74.997 and +74.998 degrees;
// - a circle through the first content rows of columns 355..464 (the notch below the
//   transducer): centre (409.50, 20.25), radius 68.83; through the last content rows of
//   columns 100..720: centre (409.50, 20.30), radius 544.70.
// Both arcs are centred on the side lines' intersection, which is what makes it a convex fan.
constexpr double kRefApexX = 409.50, kRefApexY = 20.32;
constexpr double kRefAngleDeg = 75.0;
constexpr double kRefRadiusStart = 68.8, kRefRadiusStop = 544.7;

TEST(FanDetect, FindsTheUltrasonixConvexFan) {
  const std::vector<cv::Mat> frames = read_frames(kUltrasonix);
  ASSERT_EQ(frames.size(), 5u);
  std::string report;
  const FanGeometry fan = detect_fan(frames, &report);
  SCOPED_TRACE(report);
  ASSERT_EQ(fan.kind, FanGeometry::Kind::kConvex);
  EXPECT_EQ(fan.image_width, 820);
  EXPECT_EQ(fan.image_height, 616);
  EXPECT_NEAR(fan.origin_x_px, kRefApexX, 1.5);
  EXPECT_NEAR(fan.origin_y_px, kRefApexY, 1.5);
  EXPECT_NEAR(fan.angle_min_rad / kDeg, -kRefAngleDeg, 0.5);
  EXPECT_NEAR(fan.angle_max_rad / kDeg, kRefAngleDeg, 0.5);
  EXPECT_NEAR((fan.angle_min_rad + fan.angle_max_rad) / kDeg, 0.0, 0.5);  // symmetric
  EXPECT_NEAR(fan.radius_start_px, kRefRadiusStart, 1.5);
  EXPECT_NEAR(fan.radius_stop_px, kRefRadiusStop, 1.5);
  EXPECT_TRUE(fan.validate().empty()) << fan.validate();

  // Content = any frame nonzero (the scanner's surround is exactly 0 in this recording).
  cv::Mat content = frames[0].clone();
  for (const cv::Mat& f : frames) cv::max(content, f, content);
  const Agreement a = agreement(fan, content);
  EXPECT_GE(a.coverage, 0.97);
  EXPECT_GE(a.precision, 0.90);
  EXPECT_GE(a.coverage, 0.995);  // what it actually achieves: sub-pixel edges
  EXPECT_GE(a.precision, 0.995);
  // Clip rectangle = the content's bounding box: full width (the fan runs off both sides).
  EXPECT_EQ(fan.clip_x, 0);
  EXPECT_EQ(fan.clip_w, 820);
  EXPECT_EQ(fan.clip_y, 39);
}

// Frames of a fan with known geometry: textured content (grey 20..255 with some black speckle
// inside), black surround, an overlay text block away from the fan.
std::vector<cv::Mat> draw_fan(const FanGeometry& g, int frames, unsigned seed) {
  std::mt19937 rng(seed);
  std::vector<cv::Mat> out;
  for (int k = 0; k < frames; ++k) {
    cv::Mat img(g.image_height, g.image_width, CV_8UC1, cv::Scalar(0));
    for (int y = 0; y < img.rows; ++y)
      for (int x = 0; x < img.cols; ++x)
        if (g.contains(x, y)) img.at<std::uint8_t>(y, x) = rng() % 50 == 0 ? 0 : 20 + rng() % 236;
    cv::putText(img, "12 cm  G 60", cv::Point(4, img.rows - 8), cv::FONT_HERSHEY_SIMPLEX, 0.4,
                cv::Scalar(255));
    out.push_back(img);
  }
  return out;
}

void expect_close(const FanGeometry& got, const FanGeometry& want, const std::string& report) {
  SCOPED_TRACE(report);
  ASSERT_EQ(got.kind, want.kind);
  if (want.kind == FanGeometry::Kind::kConvex) {
    EXPECT_NEAR(got.origin_x_px, want.origin_x_px, 1.0);
    EXPECT_NEAR(got.origin_y_px, want.origin_y_px, 1.0);
    EXPECT_NEAR(got.angle_min_rad / kDeg, want.angle_min_rad / kDeg, 0.25);
    EXPECT_NEAR(got.angle_max_rad / kDeg, want.angle_max_rad / kDeg, 0.25);
  } else {
    EXPECT_NEAR(got.linear_x_start_px, want.linear_x_start_px, 1.0);
    EXPECT_NEAR(got.linear_x_stop_px, want.linear_x_stop_px, 1.0);
    EXPECT_NEAR(got.origin_y_px + got.radius_start_px, want.origin_y_px + want.radius_start_px,
                1.0);
  }
  EXPECT_NEAR(got.radius_start_px + got.origin_y_px * (want.kind == FanGeometry::Kind::kLinear),
              want.radius_start_px + want.origin_y_px * (want.kind == FanGeometry::Kind::kLinear),
              1.0);
  EXPECT_NEAR(got.radius_stop_px + got.origin_y_px * (want.kind == FanGeometry::Kind::kLinear),
              want.radius_stop_px + want.origin_y_px * (want.kind == FanGeometry::Kind::kLinear),
              1.5);
}

TEST(FanDetect, SyntheticAsymmetricConvexWithApexAboveTheImage) {
  FanGeometry g;
  g.kind = FanGeometry::Kind::kConvex;
  g.image_width = 640;
  g.image_height = 480;
  g.origin_x_px = 321.3;
  g.origin_y_px = -35.6;
  g.angle_min_rad = -32.0 * kDeg;
  g.angle_max_rad = 38.0 * kDeg;
  g.radius_start_px = 90.0;
  g.radius_stop_px = 430.0;
  std::string report;
  const FanGeometry got = detect_fan(draw_fan(g, 3, 7), &report);
  expect_close(got, g, report);
}

TEST(FanDetect, SyntheticConvexWithApexInView) {
  FanGeometry g;
  g.image_width = 600;
  g.image_height = 460;
  g.origin_x_px = 300.2;
  g.origin_y_px = 40.7;
  g.angle_min_rad = -45.0 * kDeg;
  g.angle_max_rad = 45.0 * kDeg;
  g.radius_start_px = 0.0;
  g.radius_stop_px = 380.0;
  std::string report;
  const FanGeometry got = detect_fan(draw_fan(g, 2, 11), &report);
  expect_close(got, g, report);
}

TEST(FanDetect, SyntheticDeepFanWhoseOuterArcIsBelowTheImage) {
  FanGeometry g;
  g.image_width = 640;
  g.image_height = 480;
  g.origin_x_px = 330.7;
  g.origin_y_px = 12.2;
  g.angle_min_rad = -20.0 * kDeg;
  g.angle_max_rad = 20.0 * kDeg;
  g.radius_start_px = 30.0;
  g.radius_stop_px = 600.0;
  std::string report;
  const std::vector<cv::Mat> frames = draw_fan(g, 2, 13);
  const FanGeometry got = detect_fan(frames, &report);
  SCOPED_TRACE(report);
  ASSERT_EQ(got.kind, FanGeometry::Kind::kConvex);
  EXPECT_NEAR(got.origin_x_px, g.origin_x_px, 1.0);
  EXPECT_NEAR(got.origin_y_px, g.origin_y_px, 1.0);
  EXPECT_NEAR(got.angle_min_rad / kDeg, -20.0, 0.25);
  EXPECT_NEAR(got.angle_max_rad / kDeg, 20.0, 0.25);
  EXPECT_NEAR(got.radius_start_px, 30.0, 1.0);
  // The arc is out of view: the radius reaches the fan's farthest pixel in the image (the
  // bottom corners of the sector) and no further.
  const double corner = (479 - 12.2) / std::cos(20.0 * kDeg);
  EXPECT_NEAR(got.radius_stop_px, corner, 2.0);
  const Agreement a = agreement(got, frames[0]);
  EXPECT_GE(a.coverage, 0.97);  // frame 0 has 2 % black speckle: it counts as non-content here
  EXPECT_GE(a.precision, 0.97);
}

TEST(FanDetect, SyntheticLinear) {
  FanGeometry g;
  g.kind = FanGeometry::Kind::kLinear;
  g.image_width = 640;
  g.image_height = 480;
  g.linear_x_start_px = 100.5;
  g.linear_x_stop_px = 520.5;
  g.origin_y_px = 30.5;
  g.origin_x_px = 310.5;
  g.radius_start_px = 0.0;
  g.radius_stop_px = 400.0;
  std::string report;
  const FanGeometry got = detect_fan(draw_fan(g, 2, 5), &report);
  expect_close(got, g, report);
  EXPECT_EQ(got.clip_x, 101);
  EXPECT_EQ(got.clip_w, 420);
}

TEST(FanDetect, ClearErrors) {
  std::string report;
  EXPECT_THROW(detect_fan({}, &report), std::runtime_error);
  EXPECT_THROW(detect_fan({cv::Mat(10, 10, CV_8UC1, cv::Scalar(0))}, &report), std::runtime_error);
  EXPECT_THROW(detect_fan({cv::Mat(100, 100, CV_8UC1, cv::Scalar(90))}, &report),
               std::runtime_error);  // no dark surround
  EXPECT_THROW(detect_fan({cv::Mat(10, 10, CV_16UC1, cv::Scalar(0))}, &report), std::runtime_error);
  EXPECT_THROW(detect_fan({cv::Mat(10, 10, CV_8UC1), cv::Mat(10, 12, CV_8UC1)}, &report),
               std::runtime_error);
  cv::Mat disc(300, 300, CV_8UC1, cv::Scalar(0));
  cv::circle(disc, cv::Point(150, 150), 100, cv::Scalar(200), -1);
  try {
    detect_fan({disc}, &report);
    FAIL() << "a disc is not a fan";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("fan-detect"), std::string::npos) << e.what();
  }
}

// Random blobs and noise: a geometry or a std::runtime_error, never a crash.
TEST(FanDetect, RandomImagesNeverCrash) {
  std::mt19937 rng(3);
  for (int iter = 0; iter < 30; ++iter) {
    cv::Mat img(60 + rng() % 100, 60 + rng() % 100, CV_8UC1, cv::Scalar(0));
    for (int k = 0; k < 1 + iter % 5; ++k) {
      const cv::Point a(rng() % img.cols, rng() % img.rows), b(rng() % img.cols, rng() % img.rows);
      if (iter % 2)
        cv::rectangle(img, a, b, cv::Scalar(1 + rng() % 255), -1);
      else
        cv::fillConvexPoly(img, std::vector<cv::Point>{a, b, cv::Point(rng() % img.cols, 0)},
                           cv::Scalar(1 + rng() % 255));
    }
    if (iter % 3 == 0) cv::randu(img(cv::Rect(0, 0, img.cols / 2, img.rows / 2)), 0, 255);
    std::string report;
    try {
      const FanGeometry f = detect_fan({img}, &report);
      EXPECT_TRUE(f.validate().empty()) << f.validate();
    } catch (const std::runtime_error&) {
    }
  }
}

int run(std::vector<std::string> args, std::string* out, std::string* err) {
  std::vector<char*> argv;
  for (auto& a : args) argv.push_back(a.data());
  ::testing::internal::CaptureStdout();
  ::testing::internal::CaptureStderr();
  const int rc = fan_detect_command(static_cast<int>(argv.size()), argv.data());
  *out = ::testing::internal::GetCapturedStdout();
  *err = ::testing::internal::GetCapturedStderr();
  return rc;
}

TEST(FanDetect, Command) {
  std::string out, err;
  ASSERT_EQ(run({"fan-detect", kUltrasonix}, &out, &err), 0) << err;
  EXPECT_NE(out.find("[fan]\nkind = \"convex\"\nimage_size_px = [820, 616]\n"), std::string::npos)
      << out;
  EXPECT_NE(out.find("origin_px = [409.5"), std::string::npos) << out;
  EXPECT_NE(out.find("clip_size_px = [820, "), std::string::npos) << out;
  EXPECT_NE(out.find("# fan mask vs content"), std::string::npos) << out;

  ASSERT_EQ(run({"fan-detect", kUltrasonix, "--json"}, &out, &err), 0) << err;
  EXPECT_NE(out.find("\"kind\": \"convex\""), std::string::npos) << out;
  EXPECT_NE(out.find("\"coverage\": 0.99"), std::string::npos) << out;

  EXPECT_EQ(run({"fan-detect", "--help"}, &out, &err), 0);
  EXPECT_NE(out.find("usage: echosightd fan-detect FILE"), std::string::npos);
  EXPECT_EQ(run({"fan-detect"}, &out, &err), 2);
  EXPECT_NE(err.find("no input file"), std::string::npos) << err;
  EXPECT_EQ(run({"fan-detect", kUltrasonix, "--bogus"}, &out, &err), 2);
  EXPECT_EQ(run({"fan-detect", kUltrasonix, "--threshold", "x"}, &out, &err), 2);
  EXPECT_EQ(run({"fan-detect", "/nonexistent/scan.mha"}, &out, &err), 1);
  EXPECT_NE(err.find("/nonexistent/scan.mha: cannot open"), std::string::npos) << err;
  EXPECT_EQ(run({"fan-detect", "/nonexistent/scan.png"}, &out, &err), 1);
  EXPECT_NE(err.find("/nonexistent/scan.png: cannot read"), std::string::npos) << err;
}

}  // namespace
}  // namespace echosight
