#pragma once
// The headset's colours and names for part labels. The label set is inference/seg_classes.h's
// (0 none, 1-4 airplane parts, 5-7 ship parts); the headset layer may not include inference/
// (cmake/layers.txt: headset uses dds only), so the names are repeated here and a test
// (HeadsetPalette.NamesMatchTheSegmentationClasses) holds them equal. A label outside 0..7 -
// a newer model's class or a corrupt sample - is "unknown" and has its own colour.
#include <cstdint>
#include <opencv2/core.hpp>
#include <string_view>

namespace echosight::headset {

inline constexpr std::uint32_t kKnownLabelCount = 8;  // labels 0..7

// "none", "body", ... "superstructure"; "unknown" for any other value.
std::string_view label_name(std::uint32_t label) noexcept;
// The label's colour (BGR); kUnknownLabelColour for a label outside 0..7.
cv::Vec3b label_colour(std::uint32_t label) noexcept;
inline const cv::Vec3b kUnknownLabelColour{147, 20, 255};  // deep pink: no class has it

inline bool label_known(std::uint32_t label) noexcept { return label < kKnownLabelCount; }

// How a point the completion network inferred (not measured) looks over the pixel `under`:
// diagonal stripes of the label colour at 60 % over the background, 20 % between them - a
// translucent hatch, so the inferred surface is never mistaken for measured (solid) points and
// what lies behind it shows through. Never the label colour itself.
inline cv::Vec3b inferred_pixel(cv::Vec3b under, cv::Vec3b colour, int x, int y) noexcept {
  const double a = ((x + y) & 3) < 2 ? 0.6 : 0.2;
  cv::Vec3b out;
  for (int k = 0; k < 3; ++k)
    out[k] = static_cast<std::uint8_t>(a * colour[k] + (1 - a) * under[k] + 0.5);
  return out;
}

}  // namespace echosight::headset
