#include "pipeline/headset/label_palette.h"

namespace echosight::headset {

namespace {
constexpr std::string_view kNames[kKnownLabelCount] = {"none",   "body", "wing", "tail",
                                                       "engine", "hull", "deck", "superstructure"};
// BGR. Chosen apart from one another, from the unknown colour, from the white object box and
// from their own dimmed versions (x 0.35, headset_render.cpp), so a pixel's colour names its
// class in a screenshot.
const cv::Vec3b kColours[kKnownLabelCount] = {
    {200, 200, 200},  // none: grey
    {60, 60, 230},    // body: red
    {60, 200, 60},    // wing: green
    {230, 120, 40},   // tail: blue
    {40, 200, 230},   // engine: yellow
    {200, 60, 200},   // hull: purple
    {230, 230, 60},   // deck: cyan
    {0, 140, 255},    // superstructure: orange
};
}  // namespace

std::string_view label_name(std::uint32_t label) noexcept {
  return label_known(label) ? kNames[label] : std::string_view("unknown");
}

cv::Vec3b label_colour(std::uint32_t label) noexcept {
  return label_known(label) ? kColours[label] : kUnknownLabelColour;
}

}  // namespace echosight::headset
