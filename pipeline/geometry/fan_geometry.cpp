#include "pipeline/geometry/fan_geometry.h"

#include <cmath>
#include <sstream>

namespace echosight {

double FanGeometry::beam_angle_rad(int b, int n) const {
  if (kind == Kind::kLinear) return 0.0;
  if (n <= 1) return 0.5 * (angle_min_rad + angle_max_rad);
  return angle_min_rad + (angle_max_rad - angle_min_rad) * static_cast<double>(b) / (n - 1);
}

void FanGeometry::beam(int b, int n, double* start_x, double* start_y, double* dir_x,
                       double* dir_y) const {
  if (kind == Kind::kLinear) {
    const double f = n <= 1 ? 0.5 : static_cast<double>(b) / (n - 1);
    *start_x = linear_x_start_px + f * (linear_x_stop_px - linear_x_start_px);
    *start_y = origin_y_px;
    *dir_x = 0.0;
    *dir_y = 1.0;
    return;
  }
  const double a = beam_angle_rad(b, n);
  *start_x = origin_x_px;
  *start_y = origin_y_px;
  *dir_x = std::sin(a);
  *dir_y = std::cos(a);
}

bool FanGeometry::contains(double x, double y) const {
  const int cw = clip_w > 0 ? clip_w : image_width;
  const int ch = clip_h > 0 ? clip_h : image_height;
  if (x < clip_x || y < clip_y || x > clip_x + cw - 1 || y > clip_y + ch - 1) return false;
  if (x < 0 || y < 0 || x > image_width - 1 || y > image_height - 1) return false;
  if (kind == Kind::kLinear) {
    const double lo = std::fmin(linear_x_start_px, linear_x_stop_px);
    const double hi = std::fmax(linear_x_start_px, linear_x_stop_px);
    const double r = y - origin_y_px;
    return x >= lo && x <= hi && r >= radius_start_px && r <= radius_stop_px;
  }
  const double dx = x - origin_x_px, dy = y - origin_y_px;
  const double r = std::hypot(dx, dy);
  if (r < radius_start_px || r > radius_stop_px) return false;
  const double a = std::atan2(dx, dy);
  return a >= angle_min_rad && a <= angle_max_rad;
}

std::string FanGeometry::validate() const {
  std::ostringstream e;
  if (image_width <= 0 || image_height <= 0) e << "image size must be positive; ";
  if (!(radius_stop_px > radius_start_px) || radius_start_px < 0)
    e << "radius_stop_px must exceed radius_start_px >= 0; ";
  if (kind == Kind::kConvex) {
    if (!(angle_max_rad > angle_min_rad)) e << "angles_deg: max must exceed min; ";
    if (angle_max_rad - angle_min_rad > M_PI) e << "angles_deg: fan wider than 180 degrees; ";
  } else if (linear_x_start_px == linear_x_stop_px) {
    e << "linear_x_px: start and stop are equal (no width); ";
  }
  if (clip_w < 0 || clip_h < 0) e << "clip_size_px must not be negative; ";
  if (!std::isfinite(origin_x_px) || !std::isfinite(origin_y_px)) e << "origin_px not finite; ";
  std::string s = e.str();
  if (!s.empty()) s.resize(s.size() - 2);
  return s;
}

}  // namespace echosight
