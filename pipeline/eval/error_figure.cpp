#include "pipeline/eval/error_figure.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numeric>
#include <opencv2/imgproc.hpp>
#include <stdexcept>

#include "pipeline/imageio/opencv_io.h"

namespace echosight {

namespace {

// The turbo colour map as a 256-entry table, built once per figure (applyColorMap per point
// would rebuild its table every call).
struct Turbo {
  Turbo() {
    cv::Mat1b g(1, 256);
    for (int i = 0; i < 256; ++i) g(0, i) = static_cast<unsigned char>(i);
    cv::applyColorMap(g, lut, cv::COLORMAP_TURBO);
  }
  cv::Vec3b operator()(double u) const {  // u in [0, 1]
    return lut(0, static_cast<int>(std::clamp(u, 0.0, 1.0) * 255.0 + 0.5));
  }
  cv::Mat3b lut;
};

struct View {
  int ax_h, ax_v;  // coordinate indices drawn right and up
  const char* name;
};

}  // namespace

void write_error_figure(const std::string& path, const std::string& title, const EvalCloud& cloud,
                        const std::vector<TruthPoint>& visible, double tau_m) {
  // Extent: robust bounds of the visible truth and the cloud (0.2 .. 99.8 %).
  Eigen::Vector3d lo, hi;
  for (int a = 0; a < 3; ++a) {
    std::vector<double> v;
    for (const TruthPoint& t : visible) v.push_back(t.position[a]);
    for (const Eigen::Vector3d& p : cloud.points) v.push_back(p[a]);
    if (v.empty()) v = {0.0, 0.1};
    lo[a] = quantile(v, 0.002) - 0.005;
    hi[a] = quantile(v, 0.998) + 0.005;
  }
  // One scale for both views (the top view fits 900 x 600 px); z is drawn 2x when the side view
  // would be flatter than 120 px.
  const int margin = 60, bar_w = 110, title_h = 100;
  const double px_per_m =
      std::min(900.0 / std::max(hi.x() - lo.x(), 1e-3), 600.0 / std::max(hi.y() - lo.y(), 1e-3));
  const int panel_w = static_cast<int>(std::ceil((hi.x() - lo.x()) * px_per_m));
  const int top_h = static_cast<int>(std::ceil((hi.y() - lo.y()) * px_per_m));
  const double z_exag = (hi.z() - lo.z()) * px_per_m < 120 ? 2.0 : 1.0;
  const int side_h = static_cast<int>(std::ceil((hi.z() - lo.z()) * px_per_m * z_exag));
  const int W = std::max(margin + panel_w + margin + bar_w, 980);
  const int H = std::max(title_h + top_h + 50 + side_h + 80, title_h + std::max(200, top_h) + 60);
  cv::Mat3b img(H, W, cv::Vec3b(255, 255, 255));
  const View views[2] = {{0, 1, "top view (base x right, y up)"},
                         {0, 2,
                          z_exag > 1 ? "side view (base x right, z up, z drawn 2x)"
                                     : "side view (base x right, z up)"}};
  const int origins[2] = {title_h, title_h + top_h + 50};
  const int heights[2] = {top_h, side_h};
  const double vscale[2] = {1.0, z_exag};
  // Cloud points drawn in order of error so the large errors stay visible.
  std::vector<std::size_t> order(cloud.points.size());
  std::iota(order.begin(), order.end(), 0);
  std::sort(order.begin(), order.end(), [&](auto a, auto b) {
    return cloud.distance_to_truth_m[a] < cloud.distance_to_truth_m[b];
  });
  const double err_max = tau_m;
  const Turbo turbo;
  for (int v = 0; v < 2; ++v) {
    const View& vw = views[v];
    const int y0 = origins[v], h = heights[v];
    cv::rectangle(img, cv::Rect(margin, y0, panel_w, h), cv::Scalar(245, 245, 245), cv::FILLED);
    auto to_px = [&](const Eigen::Vector3d& p) {
      return cv::Point(
          margin + static_cast<int>((p[vw.ax_h] - lo[vw.ax_h]) * px_per_m),
          y0 + h - 1 - static_cast<int>((p[vw.ax_v] - lo[vw.ax_v]) * px_per_m * vscale[v]));
    };
    const cv::Rect inside(margin, y0, panel_w, h);
    for (const TruthPoint& t : visible) {
      const cv::Point q = to_px(t.position);
      if (inside.contains(q)) img(q) = cv::Vec3b(190, 190, 190);
    }
    for (std::size_t i : order) {
      const cv::Point q = to_px(cloud.points[i]);
      if (!inside.contains(q)) continue;
      const cv::Vec3b c = turbo(cloud.distance_to_truth_m[i] / err_max);
      cv::circle(img, q, 1, cv::Scalar(c[0], c[1], c[2]), cv::FILLED);
    }
    cv::rectangle(img, inside, cv::Scalar(0, 0, 0), 1);
    cv::putText(img, vw.name, cv::Point(margin, y0 - 8), cv::FONT_HERSHEY_SIMPLEX, 0.5,
                cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
  }
  // Scale bar: 50 mm, under the side view.
  const int sb_y = origins[1] + side_h + 30, sb_len = static_cast<int>(0.05 * px_per_m);
  cv::line(img, cv::Point(margin, sb_y), cv::Point(margin + sb_len, sb_y), cv::Scalar(0, 0, 0), 3);
  cv::putText(img, "50 mm", cv::Point(margin + sb_len + 8, sb_y + 5), cv::FONT_HERSHEY_SIMPLEX, 0.5,
              cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
  // Colour bar: 0 (bottom) .. tau (top), ticks every 0.25 mm.
  const int bx = W - bar_w, by0 = title_h, bh = std::max(200, top_h);
  for (int y = 0; y < bh; ++y) {
    const cv::Vec3b c = turbo(1.0 - static_cast<double>(y) / (bh - 1));
    cv::line(img, cv::Point(bx, by0 + y), cv::Point(bx + 24, by0 + y),
             cv::Scalar(c[0], c[1], c[2]));
  }
  cv::rectangle(img, cv::Rect(bx, by0, 25, bh), cv::Scalar(0, 0, 0), 1);
  for (double mm = 0; mm <= err_max * 1e3 + 1e-9; mm += 0.25) {
    const int y = by0 + bh - 1 - static_cast<int>(mm / (err_max * 1e3) * (bh - 1));
    cv::line(img, cv::Point(bx + 25, y), cv::Point(bx + 31, y), cv::Scalar(0, 0, 0));
    char t[32];
    std::snprintf(t, sizeof t, mm >= err_max * 1e3 - 1e-9 ? ">= %.2f" : "%.2f", mm);
    cv::putText(img, t, cv::Point(bx + 34, y + 4), cv::FONT_HERSHEY_SIMPLEX, 0.4,
                cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
  }
  cv::putText(img, "error, mm", cv::Point(bx - 4, by0 + bh + 18), cv::FONT_HERSHEY_SIMPLEX, 0.45,
              cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
  cv::putText(img, "grey: visible true surface", cv::Point(bx - 40, by0 + bh + 36),
              cv::FONT_HERSHEY_SIMPLEX, 0.35, cv::Scalar(90, 90, 90), 1, cv::LINE_AA);
  // The title: split at ": " into the scene line and the figures line.
  const std::size_t colon = title.find(": ");
  cv::putText(img, title.substr(0, colon), cv::Point(margin, 24), cv::FONT_HERSHEY_SIMPLEX, 0.65,
              cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
  if (colon != std::string::npos)
    cv::putText(img, title.substr(colon + 2), cv::Point(margin, 46), cv::FONT_HERSHEY_SIMPLEX, 0.55,
                cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
  char sub[160];
  std::snprintf(sub, sizeof sub,
                "%zu cloud points coloured by distance to the true surface; "
                "%zu visible truth samples",
                cloud.points.size(), visible.size());
  cv::putText(img, sub, cv::Point(margin, 66), cv::FONT_HERSHEY_SIMPLEX, 0.45,
              cv::Scalar(60, 60, 60), 1, cv::LINE_AA);
  if (!imageio::imwrite(path, img)) throw std::runtime_error(path + ": cannot write the PNG");
}

}  // namespace echosight
