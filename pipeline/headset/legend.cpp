#include "pipeline/headset/legend.h"

#include <algorithm>
#include <opencv2/imgproc.hpp>
#include <string>

namespace echosight::headset {

namespace {
constexpr int kMargin = 8, kRow = 18, kSwatch = 12, kPad = 6;
constexpr double kFontScale = 0.45;
}  // namespace

bool LegendContent::empty() const {
  return !unknown && !inferred &&
         std::none_of(known.begin(), known.end(), [](bool b) { return b; });
}

std::vector<std::uint32_t> legend_labels(const LegendContent& c) {
  std::vector<std::uint32_t> v;
  for (std::uint32_t i = 0; i < kKnownLabelCount; ++i)
    if (c.known[i]) v.push_back(i);
  if (c.unknown) v.push_back(kKnownLabelCount);
  return v;
}

cv::Rect draw_legend(cv::Mat& img, const LegendContent& c) {
  if (c.empty()) return {};
  struct Entry {
    std::string text;
    cv::Vec3b colour;
    bool hatched;
  };
  std::vector<Entry> entries;
  for (const std::uint32_t l : legend_labels(c))
    entries.push_back({std::string(label_name(l)), label_colour(l), false});
  if (c.inferred) entries.push_back({"inferred (completion)", cv::Vec3b(230, 230, 230), true});
  int text_w = 0;
  for (const auto& e : entries) {
    int base = 0;
    text_w = std::max(
        text_w, cv::getTextSize(e.text, cv::FONT_HERSHEY_SIMPLEX, kFontScale, 1, &base).width);
  }
  const cv::Rect panel = cv::Rect(kMargin, kMargin, kPad * 3 + kSwatch + text_w,
                                  kPad * 2 + kRow * static_cast<int>(entries.size())) &
                         cv::Rect(0, 0, img.cols, img.rows);
  if (panel.empty()) return {};
  // Darkened, not opaque: the scene behind stays faintly visible.
  img(panel) *= 0.3;
  for (std::size_t i = 0; i < entries.size(); ++i) {
    const int y0 = panel.y + kPad + kRow * static_cast<int>(i) + (kRow - kSwatch) / 2;
    const int x0 = panel.x + kPad;
    for (int y = y0; y < y0 + kSwatch; ++y)
      for (int x = x0; x < x0 + kSwatch; ++x) {
        if (x < 0 || y < 0 || x >= img.cols || y >= img.rows) continue;
        cv::Vec3b& px = img.at<cv::Vec3b>(y, x);
        px = entries[i].hatched ? inferred_pixel(cv::Vec3b(0, 0, 0), entries[i].colour, x, y)
                                : entries[i].colour;
      }
    cv::putText(img, entries[i].text, cv::Point(x0 + kSwatch + kPad, y0 + kSwatch - 1),
                cv::FONT_HERSHEY_SIMPLEX, kFontScale, cv::Scalar(255, 255, 255), 1, cv::LINE_AA);
  }
  return panel;
}

}  // namespace echosight::headset
