#include "tests/hil/soak_plot.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <opencv2/imgproc.hpp>

#include "pipeline/imageio/opencv_io.h"

namespace echosight::hil {

namespace {
const cv::Scalar kColours[] = {{180, 90, 20},  {30, 30, 200}, {40, 150, 40}, {0, 140, 220},
                               {150, 40, 150}, {120, 120, 0}, {60, 60, 60},  {0, 90, 160}};

std::string tick_text(double v) {
  char b[32];
  if (std::fabs(v) >= 1e4 || (std::fabs(v) < 1e-2 && v != 0))
    std::snprintf(b, sizeof b, "%.1e", v);
  else
    std::snprintf(b, sizeof b, "%.4g", v);
  return b;
}
}  // namespace

bool write_plot_png(const std::string& path, const PlotSpec& spec, std::string* error) {
  const int W = 1200, H = 560, L = 90, R = 230, T = 50, B = 60;
  cv::Mat img(H, W, CV_8UC3, cv::Scalar(255, 255, 255));
  double x0 = std::numeric_limits<double>::max(), x1 = -x0, y0 = x0, y1 = -x0;
  for (const auto& s : spec.series)
    for (std::size_t i = 0; i < s.x.size(); ++i) {
      const double y = s.y[i];
      if (!std::isfinite(y) || (spec.log_y && y <= 0)) continue;
      x0 = std::min(x0, s.x[i]), x1 = std::max(x1, s.x[i]);
      y0 = std::min(y0, y), y1 = std::max(y1, y);
    }
  for (const auto& w : spec.windows) x0 = std::min(x0, w.x0), x1 = std::max(x1, w.x1);
  if (x0 > x1) x0 = 0, x1 = 1;
  if (y0 > y1) y0 = 0, y1 = 1;
  if (spec.log_y)
    y0 = std::log10(y0), y1 = std::log10(y1);
  else
    y0 = std::min(0.0, y0);
  if (y1 - y0 < 1e-12) y1 = y0 + 1;
  if (x1 - x0 < 1e-12) x1 = x0 + 1;
  const double pad = 0.05 * (y1 - y0);
  y1 += pad;
  if (spec.log_y) y0 -= pad;
  auto px = [&](double x) { return L + static_cast<int>((x - x0) / (x1 - x0) * (W - L - R)); };
  auto py = [&](double y) {
    const double v = spec.log_y ? std::log10(y) : y;
    return H - B - static_cast<int>((v - y0) / (y1 - y0) * (H - T - B));
  };
  for (std::size_t k = 0; k < spec.windows.size(); ++k) {
    const auto& w = spec.windows[k];
    cv::rectangle(img, {px(w.x0), T}, {std::max(px(w.x1), px(w.x0) + 2), H - B},
                  cv::Scalar(215, 235, 250), cv::FILLED);
  }
  // Labels on staggered rows, so that neighbouring windows stay legible.
  for (std::size_t k = 0; k < spec.windows.size(); ++k) {
    const auto& w = spec.windows[k];
    cv::putText(img, w.label, {px(w.x0) + 2, T + 12 + 13 * static_cast<int>(k % 6)},
                cv::FONT_HERSHEY_SIMPLEX, 0.38, cv::Scalar(30, 70, 130), 1, cv::LINE_AA);
  }
  cv::rectangle(img, {L, T}, {W - R, H - B}, cv::Scalar(0, 0, 0), 1);
  for (int i = 0; i <= 5; ++i) {
    const double xv = x0 + (x1 - x0) * i / 5;
    cv::putText(img, tick_text(xv), {px(xv) - 15, H - B + 18}, cv::FONT_HERSHEY_SIMPLEX, 0.45,
                cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
    const double yv = y0 + (y1 - y0) * i / 5;
    const double shown = spec.log_y ? std::pow(10.0, yv) : yv;
    const int y = H - B - static_cast<int>(i / 5.0 * (H - T - B));
    cv::line(img, {L, y}, {W - R, y}, cv::Scalar(230, 230, 230), 1);
    cv::putText(img, tick_text(shown), {5, y + 4}, cv::FONT_HERSHEY_SIMPLEX, 0.45,
                cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
  }
  cv::putText(img, spec.title, {L, 30}, cv::FONT_HERSHEY_SIMPLEX, 0.7, cv::Scalar(0, 0, 0), 1,
              cv::LINE_AA);
  cv::putText(img, spec.x_label, {(W - R + L) / 2 - 60, H - 15}, cv::FONT_HERSHEY_SIMPLEX, 0.5,
              cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
  cv::putText(img, spec.y_label, {5, T - 10}, cv::FONT_HERSHEY_SIMPLEX, 0.5, cv::Scalar(0, 0, 0), 1,
              cv::LINE_AA);
  int legend_y = T + 10;
  for (std::size_t k = 0; k < spec.series.size(); ++k) {
    const auto& s = spec.series[k];
    const cv::Scalar c = kColours[k % std::size(kColours)];
    std::vector<cv::Point> pts;
    for (std::size_t i = 0; i < s.x.size(); ++i) {
      if (!std::isfinite(s.y[i]) || (spec.log_y && s.y[i] <= 0)) continue;
      pts.emplace_back(px(s.x[i]), py(s.y[i]));
    }
    if (s.points)
      for (const auto& p : pts) cv::circle(img, p, 1, c, cv::FILLED);
    else if (pts.size() > 1)
      cv::polylines(img, pts, false, c, 2, cv::LINE_AA);
    cv::line(img, {W - R + 10, legend_y}, {W - R + 30, legend_y}, c, 3);
    cv::putText(img, s.name, {W - R + 35, legend_y + 4}, cv::FONT_HERSHEY_SIMPLEX, 0.42,
                cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
    legend_y += 18;
  }
  if (!imageio::imwrite(path, img)) {
    *error = path + ": cannot write the PNG";
    return false;
  }
  return true;
}

}  // namespace echosight::hil
