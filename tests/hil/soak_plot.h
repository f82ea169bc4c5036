#pragma once
// Line plots as PNG (OpenCV drawing): the soak report's latency, RSS and drops over time, with
// the fault windows shaded and labelled, readable at a glance.
#include <string>
#include <vector>

namespace echosight::hil {

struct PlotSeries {
  std::string name;
  std::vector<double> x, y;
  bool points = false;  // dots instead of a line (many samples, e.g. per-frame latency)
};

struct PlotWindow {  // a shaded interval on the x axis
  double x0, x1;
  std::string label;
};

struct PlotSpec {
  std::string title, x_label, y_label;
  bool log_y = false;
  std::vector<PlotSeries> series;
  std::vector<PlotWindow> windows;
};

// False (and *error) if the PNG cannot be written.
bool write_plot_png(const std::string& path, const PlotSpec& spec, std::string* error);

}  // namespace echosight::hil
