// The headset's view of the inference results (pipeline/headset/headset_render.h): part labels
// in their palette colours with a legend of exactly the classes drawn, a label outside the
// known classes in the unknown colour, the inferred (completed) surface drawn unlike the
// measured points, the object of interest outlined with the rest dimmed, and the layers. The
// images go through PNG encoding, as --out writes them.
#include <gtest/gtest.h>

#include <map>
#include <set>

#include "inference/seg_classes.h"
#include "pipeline/headset/headset_render.h"
#include "pipeline/headset/label_palette.h"
#include "pipeline/headset/legend.h"
#include "pipeline/imageio/opencv_io.h"
#include "tests/dds/headset_test_clouds.h"

using namespace echosight;
using namespace echosight::headset;
using echosight::test::grid;

namespace headset_view_test {

constexpr int kW = 640, kH = 480;
// Looking straight down from 0.5 m above the origin: base (x, y) -> pixel
// (320 + 1108.5 x, 240 - 1108.5 y).
Camera camera() { return overhead_camera(Eigen::Vector3d::Zero(), 0.5, kW, kH, 60.0); }

cv::Mat through_png(const cv::Mat& img) {
  std::vector<std::uint8_t> png;
  EXPECT_TRUE(imageio::imencode(".png", img, &png));
  return imageio::imdecode(png, cv::IMREAD_COLOR);
}

cv::Mat render(const HeadsetScene& s, ColourBy by = ColourBy::kAuto, Layers layers = {}) {
  return through_png(render_view(s, camera(), {by, layers, ""}));
}

// Pixels of exactly colour c in rect r (default: all).
int count(const cv::Mat& img, cv::Vec3b c, cv::Rect r = cv::Rect(0, 0, kW, kH)) {
  int n = 0;
  for (int y = r.y; y < r.y + r.height; ++y)
    for (int x = r.x; x < r.x + r.width; ++x) n += img.at<cv::Vec3b>(y, x) == c;
  return n;
}

// The pixel rect a square of side `m` metres centred at base (x, y) covers, padded by the splat.
cv::Rect rect_of(double x, double y, double m) {
  const double f = camera().focal_px() / 0.5;
  const int half = static_cast<int>(0.5 * m * f) + 2;
  const int u = static_cast<int>(320 + f * x), v = static_cast<int>(240 - f * y);
  return cv::Rect(u - half, v - half, 2 * half, 2 * half);
}

// A 20 x 20 patch of scene voxels (2 mm pitch, 4 cm square) with one label at (x, y).
void patch(std::vector<dds::ScenePoint>* pts, double x, double y, std::uint32_t label) {
  grid(x, y, 0.0, 20, 0.002, [&](float px, float py, float pz) {
    pts->push_back({px, py, pz, 200.f, 1u, label, 0.9f});
  });
}

HeadsetScene scene_of(const std::vector<dds::ScenePoint>& pts) {
  HeadsetScene s;
  auto c = test::scene_cloud(pts);
  EXPECT_TRUE(s.on_scene(c->msg));
  return s;
}

TEST(HeadsetPalette, NamesMatchTheSegmentationClasses) {
  for (int c = 0; c < seg::kSegClassCount; ++c)
    EXPECT_EQ(label_name(static_cast<std::uint32_t>(c)), seg::seg_class_name(c)) << c;
  EXPECT_EQ(static_cast<int>(kKnownLabelCount), seg::kSegClassCount);
  EXPECT_EQ(label_name(kKnownLabelCount), "unknown");
  EXPECT_EQ(label_name(0xffffffffu), "unknown");
  // Every colour tells its class: all different, and none is another's dimmed version.
  std::set<std::tuple<int, int, int>> seen;
  for (std::uint32_t l = 0; l <= kKnownLabelCount; ++l) {
    const cv::Vec3b c = label_colour(l);
    EXPECT_TRUE(seen.insert({c[0], c[1], c[2]}).second) << "label " << l << " repeats a colour";
  }
  for (std::uint32_t l = 0; l <= kKnownLabelCount; ++l) {
    const cv::Vec3b c = label_colour(l);
    const std::tuple<int, int, int> dim{static_cast<int>(c[0] * 0.35),
                                        static_cast<int>(c[1] * 0.35),
                                        static_cast<int>(c[2] * 0.35)};
    EXPECT_EQ(seen.count(dim), 0u) << l;
  }
}

TEST(HeadsetView, LabelColoursAndALegendOfOnlyTheClassesPresent) {
  std::vector<dds::ScenePoint> pts;
  patch(&pts, 0.05, 0.05, 1);   // body
  patch(&pts, 0.12, 0.05, 2);   // wing
  patch(&pts, 0.05, -0.05, 5);  // hull
  patch(&pts, 0.12, -0.05, 0);  // none
  const HeadsetScene s = scene_of(pts);
  const cv::Mat img = render(s);
  for (auto [l, x, y] : {std::tuple{1u, 0.05, 0.05}, std::tuple{2u, 0.12, 0.05},
                         std::tuple{5u, 0.05, -0.05}, std::tuple{0u, 0.12, -0.05}}) {
    // The 4 cm patch is ~44 px square: nearly all of it in the class colour.
    const cv::Rect r = rect_of(x, y, 0.04);
    EXPECT_GT(count(img, label_colour(l), r), 1500) << label_name(l);
  }
  // The legend: a swatch of each class drawn (12 x 12 px, top-left), none of the others.
  const cv::Rect legend(0, 0, 200, 200);
  for (std::uint32_t l : {1u, 2u, 5u})
    EXPECT_EQ(count(img, label_colour(l), legend), 144) << label_name(l);
  // "none" is grey: the white anti-aliased text may hit that grey too.
  EXPECT_GE(count(img, label_colour(0), legend), 144);
  for (std::uint32_t l : {3u, 4u, 6u, 7u, kKnownLabelCount})
    EXPECT_EQ(count(img, label_colour(l)), 0) << label_name(l) << " is not in the scene";
  LegendContent content;
  for (std::uint32_t l : {5u, 1u, 2u, 0u, 1u}) content.add_label(l);
  EXPECT_EQ(legend_labels(content), (std::vector<std::uint32_t>{0, 1, 2, 5}));

  // Without the legend layer no swatch is drawn.
  Layers no_legend;
  no_legend.set(Layer::kLegend, false);
  EXPECT_EQ(count(render(s, ColourBy::kAuto, no_legend), label_colour(1), legend), 0);
}

TEST(HeadsetView, ALabelOutsideTheKnownClassesIsDrawnUnknown) {
  std::vector<dds::ScenePoint> pts;
  patch(&pts, 0.05, 0.05, 8);
  patch(&pts, 0.12, 0.05, 1000);
  patch(&pts, 0.05, -0.05, 0xffffffffu);
  patch(&pts, 0.12, -0.05, 3);
  HeadsetScene s = scene_of(pts);
  // Also in the segmentation and the completed object, where the label comes too.
  std::vector<dds::LabelPoint> seg;
  grid(-0.1, 0.0, 0.0, 10, 0.002, [&](float x, float y, float z) {
    seg.push_back({x, y, z, 0x80000000u});
  });
  auto seg_cloud = test::label_cloud(seg);
  ASSERT_TRUE(s.on_segmentation(seg_cloud->msg));
  std::vector<dds::CompletedPoint> done;
  grid(-0.1, -0.1, 0.0, 10, 0.002, [&](float x, float y, float z) {
    done.push_back({x, y, z, 77u, 1, {}});
  });
  test::OwnedCompleted c;
  c.add(1, 99, test::completed_cloud(done));
  ASSERT_TRUE(s.on_completed(c.sync()));

  const cv::Mat img = render(s);
  for (auto [x, y] : {std::pair{0.05, 0.05}, std::pair{0.12, 0.05}, std::pair{0.05, -0.05},
                      std::pair{-0.1, 0.0}, std::pair{-0.1, -0.1}})
    EXPECT_GT(count(img, kUnknownLabelColour, rect_of(x, y, 0.02)), 300) << x << "," << y;
  EXPECT_GT(count(img, label_colour(3), rect_of(0.12, -0.05, 0.04)), 1500);
  // One legend entry for all the unknown labels.
  EXPECT_EQ(count(img, kUnknownLabelColour, cv::Rect(0, 0, 200, 200)), 144);
}

TEST(HeadsetView, InferredPointsAreDrawnUnlikeMeasuredOnes) {
  // One completed object, label engine: measured points on the left, inferred on the right,
  // and inferred points also right behind (below) the measured patch.
  std::vector<dds::CompletedPoint> done;
  grid(-0.05, 0.0, 0.0, 20, 0.002, [&](float x, float y, float z) {
    done.push_back({x, y, z, 4u, 1, {}});
    done.push_back({x, y, z - 0.02f, 4u, 0, {}});  // hidden by the measured surface
  });
  grid(0.05, 0.0, 0.0, 20, 0.002, [&](float x, float y, float z) {
    done.push_back({x, y, z, 4u, 0, {}});
  });
  HeadsetScene s;
  test::OwnedCompleted c;
  c.add(7, 4, test::completed_cloud(done));
  ASSERT_TRUE(s.on_completed(c.sync()));
  EXPECT_EQ(s.completed_inferred(), 800u);
  Layers layers;
  layers.set(Layer::kLegend, false);
  const cv::Mat img = render(s, ColourBy::kAuto, layers);
  const cv::Vec3b engine = label_colour(4);
  const cv::Rect measured = rect_of(-0.05, 0.0, 0.036), inferred = rect_of(0.05, 0.0, 0.036);
  // Measured: solid, the class colour; the inferred points behind it do not show through.
  EXPECT_EQ(count(img, engine, measured), measured.area());
  // Inferred: never the class colour itself, but drawn (a hatch of at least two shades, each
  // a blend of the class colour over the black background).
  EXPECT_EQ(count(img, engine, inferred), 0);
  std::map<std::tuple<int, int, int>, int> shades;
  for (int y = inferred.y; y < inferred.y + inferred.height; ++y)
    for (int x = inferred.x; x < inferred.x + inferred.width; ++x) {
      const cv::Vec3b p = img.at<cv::Vec3b>(y, x);
      if (p == cv::Vec3b(0, 0, 0)) continue;
      ++shades[{p[0], p[1], p[2]}];
      for (int k = 0; k < 3; ++k) EXPECT_LT(p[k], engine[k] == 0 ? 1 : engine[k]);
    }
  EXPECT_GE(shades.size(), 2u) << "hatched";
  int drawn = 0;
  for (const auto& [shade, n] : shades) drawn += n;
  EXPECT_GT(drawn, inferred.area() * 9 / 10) << "the inferred patch is drawn, translucent";
  // With the completion layer off, neither is drawn.
  layers.set(Layer::kCompletion, false);
  EXPECT_EQ(cv::countNonZero(render(s, ColourBy::kAuto, layers).reshape(1)), 0);
}

TEST(HeadsetView, TheObjectOfInterestIsOutlinedAndTheRestDimmed) {
  std::vector<dds::ScenePoint> pts;
  patch(&pts, 0.05, 0.0, 1);   // inside the box
  patch(&pts, -0.12, 0.0, 0);  // outside
  HeadsetScene s = scene_of(pts);
  test::OwnedDetected d;
  d.add(1, 1, 0.9f, 0.05, 0.0, 0.0, 0.06, 0.06, 0.02);
  ASSERT_TRUE(s.on_detected(d.sync()));
  Layers layers;
  layers.set(Layer::kLegend, false);
  const cv::Mat img = render(s, ColourBy::kLabel, layers);
  EXPECT_GT(count(img, label_colour(1), rect_of(0.05, 0.0, 0.04)), 1500);
  const cv::Vec3b none = label_colour(0);
  const cv::Vec3b dim(static_cast<std::uint8_t>(none[0] * 0.35),
                      static_cast<std::uint8_t>(none[1] * 0.35),
                      static_cast<std::uint8_t>(none[2] * 0.35));
  EXPECT_EQ(count(img, none, rect_of(-0.12, 0.0, 0.04)), 0) << "outside the box: dimmed";
  EXPECT_GT(count(img, dim, rect_of(-0.12, 0.0, 0.04)), 1500);
  // The box's outline: white pixels on the box's projected edge (6 cm square -> ~67 px).
  const cv::Rect box = rect_of(0.05, 0.0, 0.06);
  int white = 0;
  for (int y = box.y - 4; y < box.y + box.height + 4; ++y)
    for (int x = box.x - 4; x < box.x + box.width + 4; ++x) {
      const cv::Vec3b p = img.at<cv::Vec3b>(y, x);
      white += p[0] > 240 && p[1] > 240 && p[2] > 240;
    }
  EXPECT_GT(white, 150) << "the box is outlined";
  // Object layer off: nothing dimmed, no outline.
  layers.set(Layer::kObject, false);
  const cv::Mat plain = render(s, ColourBy::kLabel, layers);
  EXPECT_GT(count(plain, none, rect_of(-0.12, 0.0, 0.04)), 1500);
  EXPECT_EQ(count(plain, dim, rect_of(-0.12, 0.0, 0.04)), 0);
}

TEST(HeadsetView, LayersParseAndSwitchOff) {
  Layers l;
  std::string error;
  ASSERT_TRUE(parse_layers("scene,completion", &l, &error));
  EXPECT_EQ(l.names(), "scene,completion");
  ASSERT_TRUE(parse_layers("all", &l, &error));
  EXPECT_EQ(l.names(), "scene,frames,segmentation,object,completion,legend,probe");
  ASSERT_TRUE(parse_layers("none", &l, &error));
  EXPECT_EQ(l.names(), "");
  EXPECT_FALSE(parse_layers("scene,labels", &l, &error));
  EXPECT_NE(error.find("labels"), std::string::npos) << error;

  std::vector<dds::ScenePoint> pts;
  patch(&pts, 0.0, 0.0, 2);
  HeadsetScene s = scene_of(pts);
  s.on_probe_pose(Eigen::Isometry3d::Identity());
  Layers none;
  ASSERT_TRUE(parse_layers("none", &none, &error));
  EXPECT_EQ(cv::countNonZero(render(s, ColourBy::kAuto, none).reshape(1)), 0);
  Layers scene_only;
  ASSERT_TRUE(parse_layers("scene", &scene_only, &error));
  const cv::Mat img = render(s, ColourBy::kAuto, scene_only);
  EXPECT_GT(count(img, label_colour(2)), 1500);
}

}  // namespace headset_view_test
