#include "pipeline/headset/headset_render.h"

#include <cmath>
#include <limits>
#include <opencv2/imgproc.hpp>

namespace echosight::headset {

double Camera::focal_px() const { return 0.5 * width / std::tan(0.5 * fov_deg * M_PI / 180.0); }

bool Camera::project(const Eigen::Vector3d& p_base, double* u, double* v, double* depth) const {
  const Eigen::Vector3d c = camera_to_base.inverse() * p_base;
  if (c.z() <= 1e-6) return false;
  const double f = focal_px();
  *u = f * c.x() / c.z() + 0.5 * width;
  *v = f * c.y() / c.z() + 0.5 * height;
  *depth = c.z();
  return true;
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

cv::Vec3b label_colour(std::uint32_t label) {
  static const cv::Vec3b palette[] = {{200, 200, 200}, {60, 60, 230},  {60, 200, 60},
                                      {230, 120, 40},  {40, 200, 230}, {200, 60, 200},
                                      {230, 230, 60},  {120, 60, 230}};
  return palette[label % (sizeof palette / sizeof palette[0])];
}

}  // namespace

cv::Mat render_view(const std::vector<ViewPoint>& points,
                    const std::optional<Eigen::Isometry3d>& probe_to_base, const Camera& cam,
                    ColourBy colour) {
  cv::Mat img(cam.height, cam.width, CV_8UC3, cv::Scalar(0, 0, 0));
  cv::Mat zbuf(cam.height, cam.width, CV_32F, cv::Scalar(std::numeric_limits<float>::infinity()));
  bool by_label = colour == ColourBy::kLabel;
  if (colour == ColourBy::kAuto)
    for (const auto& p : points)
      if (p.label != 0) {
        by_label = true;
        break;
      }
  cv::Mat lut(1, 256, CV_8UC1);
  for (int i = 0; i < 256; ++i) lut.at<std::uint8_t>(i) = static_cast<std::uint8_t>(i);
  cv::Mat turbo;
  cv::applyColorMap(lut, turbo, cv::COLORMAP_TURBO);
  for (const auto& p : points) {
    double u, v, d;
    if (!cam.project(Eigen::Vector3d(p.x, p.y, p.z), &u, &v, &d)) continue;
    const int cu = static_cast<int>(std::lround(u)), cv_ = static_cast<int>(std::lround(v));
    const cv::Vec3b c =
        by_label ? label_colour(p.label)
                 : turbo.at<cv::Vec3b>(0, std::clamp(static_cast<int>(p.intensity), 0, 255));
    for (int dy = -1; dy <= 1; ++dy)
      for (int dx = -1; dx <= 1; ++dx) {
        const int x = cu + dx, y = cv_ + dy;
        if (x < 0 || y < 0 || x >= cam.width || y >= cam.height) continue;
        float& z = zbuf.at<float>(y, x);
        if (d < z) {
          z = static_cast<float>(d);
          img.at<cv::Vec3b>(y, x) = c;
        }
      }
  }
  if (probe_to_base) {
    double u0, v0, d;
    if (cam.project(probe_to_base->translation(), &u0, &v0, &d)) {
      const cv::Point o(static_cast<int>(u0), static_cast<int>(v0));
      const cv::Scalar axis_colour[] = {{0, 0, 255}, {0, 255, 0}, {255, 0, 0}};
      for (int a = 0; a < 3; ++a) {
        double u, v;
        if (cam.project(*probe_to_base * (0.02 * Eigen::Vector3d::Unit(a)), &u, &v, &d))
          cv::line(img, o, cv::Point(static_cast<int>(u), static_cast<int>(v)), axis_colour[a], 2,
                   cv::LINE_AA);
      }
      cv::circle(img, o, 6, cv::Scalar(255, 255, 255), 2, cv::LINE_AA);
    }
  }
  return img;
}

}  // namespace echosight::headset
