#include "pipeline/headset/headset_render.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <opencv2/imgproc.hpp>

#include "pipeline/headset/legend.h"

namespace echosight::headset {

double Camera::focal_px() const { return 0.5 * width / std::tan(0.5 * fov_deg * M_PI / 180.0); }

bool Camera::project(const Eigen::Vector3d& p_base, double* u, double* v, double* depth) const {
  const Eigen::Vector3d c = camera_to_base.inverse() * p_base;
  if (!(c.z() > 1e-6)) return false;
  const double f = focal_px();
  *u = f * c.x() / c.z() + 0.5 * width;
  *v = f * c.y() / c.z() + 0.5 * height;
  *depth = c.z();
  // Far outside the image (a point just in front of the camera plane): not drawn, and never
  // converted to int.
  return std::abs(*u) < 1e7 && std::abs(*v) < 1e7;
}

Camera overhead_camera(const Eigen::Vector3d& target, double height_m, int width, int height,
                       double fov_deg) {
  Camera cam;
  cam.width = width;
  cam.height = height;
  cam.fov_deg = fov_deg;
  Eigen::Matrix3d r;
  r.col(0) = Eigen::Vector3d::UnitX();
  r.col(1) = -Eigen::Vector3d::UnitY();
  r.col(2) = -Eigen::Vector3d::UnitZ();
  cam.camera_to_base.linear() = r;
  cam.camera_to_base.translation() = target + Eigen::Vector3d(0, 0, height_m);
  return cam;
}

namespace {

constexpr double kDim = 0.35;        // points outside the object of interest
constexpr float kBoxMargin = 0.01f;  // metres: a voxel on the box's face is inside

// The image, its z-buffer and the camera, for splatting.
struct Canvas {
  const Camera& cam;
  cv::Mat img, z;
  // Splats a 3x3 square of colour c at p where it is nearer than what is there (ties: `ties`
  // wins, so a newer layer at the same voxel replaces an older one).
  void splat(const Eigen::Vector3d& p, const cv::Vec3b& c, bool ties) {
    double u, v, d;
    if (!cam.project(p, &u, &v, &d)) return;
    const int cu = static_cast<int>(std::lround(u)), cv_ = static_cast<int>(std::lround(v));
    for (int dy = -1; dy <= 1; ++dy)
      for (int dx = -1; dx <= 1; ++dx) {
        const int x = cu + dx, y = cv_ + dy;
        if (x < 0 || y < 0 || x >= img.cols || y >= img.rows) continue;
        float& zz = z.at<float>(y, x);
        if (d < zz || (ties && d == zz)) {
          zz = static_cast<float>(d);
          img.at<cv::Vec3b>(y, x) = c;
        }
      }
  }
};

bool inside(const ObjectBox& b, float x, float y, float z) {
  const Eigen::Vector3f h = 0.5f * b.extent + Eigen::Vector3f::Constant(kBoxMargin);
  return std::abs(x - b.centre.x()) <= h.x() && std::abs(y - b.centre.y()) <= h.y() &&
         std::abs(z - b.centre.z()) <= h.z();
}

cv::Vec3b dimmed(cv::Vec3b c) {
  return cv::Vec3b(static_cast<std::uint8_t>(c[0] * kDim), static_cast<std::uint8_t>(c[1] * kDim),
                   static_cast<std::uint8_t>(c[2] * kDim));
}

void draw_box(cv::Mat& img, const Camera& cam, const ObjectBox& b) {
  Eigen::Vector3d corner[8];
  double u[8], v[8], d;
  bool ok[8];
  for (int i = 0; i < 8; ++i) {
    const Eigen::Vector3f s((i & 1) ? 0.5f : -0.5f, (i & 2) ? 0.5f : -0.5f, (i & 4) ? 0.5f : -0.5f);
    corner[i] = (b.centre + s.cwiseProduct(b.extent)).cast<double>();
    ok[i] = cam.project(corner[i], &u[i], &v[i], &d);
  }
  const cv::Scalar white(255, 255, 255);
  int top = -1;
  for (int i = 0; i < 8; ++i)
    for (int bit = 1; bit < 8; bit <<= 1) {
      const int j = i | bit;
      if ((i & bit) || !ok[i] || !ok[j]) continue;
      // Crisp (not anti-aliased): a one-pixel white outline reads over any colour.
      cv::line(img, cv::Point(static_cast<int>(u[i]), static_cast<int>(v[i])),
               cv::Point(static_cast<int>(u[j]), static_cast<int>(v[j])), white, 1, cv::LINE_8);
    }
  for (int i = 0; i < 8; ++i)
    if (ok[i] && (top < 0 || v[i] < v[top])) top = i;
  if (top < 0) return;
  char text[64];
  std::snprintf(text, sizeof text, "%.*s %.2f", static_cast<int>(label_name(b.label).size()),
                label_name(b.label).data(), static_cast<double>(b.score));
  cv::putText(img, text, cv::Point(static_cast<int>(u[top]), static_cast<int>(v[top]) - 4),
              cv::FONT_HERSHEY_SIMPLEX, 0.45, white, 1, cv::LINE_AA);
}

void draw_probe(cv::Mat& img, const Camera& cam, const Eigen::Isometry3d& probe_to_base) {
  double u0, v0, d;
  if (!cam.project(probe_to_base.translation(), &u0, &v0, &d)) return;
  const cv::Point o(static_cast<int>(u0), static_cast<int>(v0));
  const cv::Scalar axis_colour[] = {{0, 0, 255}, {0, 255, 0}, {255, 0, 0}};
  for (int a = 0; a < 3; ++a) {
    double u, v;
    if (cam.project(probe_to_base * (0.02 * Eigen::Vector3d::Unit(a)), &u, &v, &d))
      cv::line(img, o, cv::Point(static_cast<int>(u), static_cast<int>(v)), axis_colour[a], 2,
               cv::LINE_AA);
  }
  cv::circle(img, o, 6, cv::Scalar(255, 255, 255), 2, cv::LINE_AA);
}

}  // namespace

cv::Mat render_view(const HeadsetScene& scene, const Camera& cam, const RenderOptions& opt) {
  const Layers& on = opt.layers;
  Canvas canvas{
      cam, cv::Mat(cam.height, cam.width, CV_8UC3, cv::Scalar(0, 0, 0)),
      cv::Mat(cam.height, cam.width, CV_32F, cv::Scalar(std::numeric_limits<float>::infinity()))};
  // The colouring follows the data, not the layers shown (hiding the scene must not turn the
  // rest to intensity colours).
  const std::vector<ViewPoint> all_scene = scene.scene_points(),
                               all_seg = scene.segmentation_points();
  bool by_label = opt.colour == ColourBy::kLabel;
  if (opt.colour == ColourBy::kAuto) {
    const auto labelled = [](const ViewPoint& p) { return p.label != 0; };
    by_label = std::any_of(all_scene.begin(), all_scene.end(), labelled) ||
               std::any_of(all_seg.begin(), all_seg.end(), labelled);
  }
  const std::vector<ViewPoint> none;
  const std::vector<ViewPoint>& scene_pts = on[Layer::kScene] ? all_scene : none;
  const std::vector<ViewPoint> frame_pts =
      on[Layer::kFrames] ? scene.frame_points_since_scene() : std::vector<ViewPoint>{};
  // The segmentation's points are scene voxels with nothing but a label: drawn when colouring
  // by label.
  const std::vector<ViewPoint>& seg_pts = on[Layer::kSegmentation] && by_label ? all_seg : none;
  const std::vector<ObjectBox>& boxes =
      on[Layer::kObject] ? scene.objects() : std::vector<ObjectBox>{};
  LegendContent legend;

  cv::Mat lut(1, 256, CV_8UC1);
  for (int i = 0; i < 256; ++i) lut.at<std::uint8_t>(i) = static_cast<std::uint8_t>(i);
  cv::Mat turbo;
  cv::applyColorMap(lut, turbo, cv::COLORMAP_TURBO);
  auto colour_of = [&](const ViewPoint& p) {
    cv::Vec3b c;
    if (by_label) {
      c = label_colour(p.label);
    } else {
      c = turbo.at<cv::Vec3b>(0, std::clamp(static_cast<int>(p.intensity), 0, 255));
    }
    if (!boxes.empty() && std::none_of(boxes.begin(), boxes.end(), [&](const ObjectBox& b) {
          return inside(b, p.x, p.y, p.z);
        }))
      return dimmed(c);
    if (by_label) legend.add_label(p.label);
    return c;
  };
  for (const auto& pts : {&scene_pts, &frame_pts})
    for (const auto& p : *pts) canvas.splat(Eigen::Vector3d(p.x, p.y, p.z), colour_of(p), false);
  for (const auto& p : seg_pts) canvas.splat(Eigen::Vector3d(p.x, p.y, p.z), colour_of(p), true);

  if (on[Layer::kCompletion]) {
    const auto& done = scene.completed();
    for (const auto& p : done)
      if (p.measured) {
        canvas.splat(Eigen::Vector3d(p.x, p.y, p.z), label_colour(p.label), true);
        legend.add_label(p.label);
      }
    // Inferred points: their own nearest-point buffer, then one blend over the opaque image,
    // so overlapping inferred splats do not add up to a solid colour.
    Canvas inf{
        cam, cv::Mat(cam.height, cam.width, CV_8UC3, cv::Scalar(0, 0, 0)),
        cv::Mat(cam.height, cam.width, CV_32F, cv::Scalar(std::numeric_limits<float>::infinity()))};
    bool any = false;
    for (const auto& p : done)
      if (!p.measured) {
        inf.splat(Eigen::Vector3d(p.x, p.y, p.z), label_colour(p.label), false);
        legend.add_label(p.label);
        any = true;
      }
    if (any) {
      legend.inferred = true;
      for (int y = 0; y < cam.height; ++y)
        for (int x = 0; x < cam.width; ++x)
          if (inf.z.at<float>(y, x) < canvas.z.at<float>(y, x))
            canvas.img.at<cv::Vec3b>(y, x) =
                inferred_pixel(canvas.img.at<cv::Vec3b>(y, x), inf.img.at<cv::Vec3b>(y, x), x, y);
    }
  }
  for (const auto& b : boxes) draw_box(canvas.img, cam, b);
  if (on[Layer::kProbe] && scene.probe_to_base())
    draw_probe(canvas.img, cam, *scene.probe_to_base());
  if (on[Layer::kLegend]) draw_legend(canvas.img, legend);
  if (!opt.footer.empty())
    cv::putText(canvas.img, opt.footer, cv::Point(6, cam.height - 8), cv::FONT_HERSHEY_SIMPLEX, 0.4,
                cv::Scalar(170, 170, 170), 1, cv::LINE_AA);
  return canvas.img;
}

}  // namespace echosight::headset
