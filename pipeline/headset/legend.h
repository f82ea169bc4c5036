#pragma once
// The legend drawn on the view: one swatch + name per part label drawn (only the classes
// present), "unknown" when a label outside the known classes was drawn, and the hatched swatch
// of the inferred (completed) surface when some was drawn. Top-left, on a darkened panel.
#include <array>
#include <cstdint>
#include <opencv2/core.hpp>
#include <vector>

#include "pipeline/headset/label_palette.h"

namespace echosight::headset {

struct LegendContent {
  std::array<bool, kKnownLabelCount> known{};  // label i drawn
  bool unknown = false;                        // a label outside 0..7 drawn
  bool inferred = false;                       // inferred completion points drawn
  void add_label(std::uint32_t label) {
    if (label_known(label))
      known[label] = true;
    else
      unknown = true;
  }
  bool empty() const;
};

// The entries in drawing order: known labels ascending, then unknown (as kKnownLabelCount).
std::vector<std::uint32_t> legend_labels(const LegendContent& c);

// Draws the legend onto img (BGR) and returns the panel's rectangle (empty when nothing to
// show).
cv::Rect draw_legend(cv::Mat& img, const LegendContent& c);

}  // namespace echosight::headset
