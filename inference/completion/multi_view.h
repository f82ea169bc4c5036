#pragma once
// A set of ViewRig::kViews XYZ images, the network's input and output: views x H x W x 3 floats,
// row-major [view][row][col][channel] (the paper's 4 x 256 x 256 x 3). A foreground pixel holds
// the point nearest to the camera along its ray, encoded as 0.5 + 0.5 * p (p in the normalised
// object frame, |p| <= 1), so every channel is in [0, 1]; background is 0 in all three channels.
// No point of the unit sphere encodes to within 0.5 (sqrt 3 - 1) = 0.366 of 0, so a pixel is
// foreground when its encoded value is farther than kForegroundThreshold from 0 - a test that
// also separates a network's near-zero background from surface values.
#include <Eigen/Core>
#include <cstddef>
#include <vector>

#include "inference/completion/view_rig.h"

namespace echosight::completion {

inline constexpr float kForegroundThreshold = 0.18f;

inline Eigen::Vector3f encode_xyz(const Eigen::Vector3f& p) {
  return (0.5f * p.array() + 0.5f).matrix();
}
inline Eigen::Vector3f decode_xyz(const Eigen::Vector3f& e) {
  return (2.0f * e.array() - 1.0f).matrix();
}

struct MultiView {
  int views = ViewRig::kViews, height = 0, width = 0;
  std::vector<float> data;  // views * height * width * 3

  MultiView() = default;
  MultiView(int h, int w) : height(h), width(w), data(pixel_count() * 3, 0.0f) {}
  std::size_t pixel_count() const noexcept {
    return static_cast<std::size_t>(views) * static_cast<std::size_t>(height) *
           static_cast<std::size_t>(width);
  }
  std::size_t index(int v, int row, int col) const noexcept {
    return (static_cast<std::size_t>(v) * static_cast<std::size_t>(height) +
            static_cast<std::size_t>(row)) *
               static_cast<std::size_t>(width) +
           static_cast<std::size_t>(col);
  }
  Eigen::Map<Eigen::Vector3f> at(int v, int row, int col) {
    return Eigen::Map<Eigen::Vector3f>(&data[3 * index(v, row, col)]);
  }
  Eigen::Map<const Eigen::Vector3f> at(int v, int row, int col) const {
    return Eigen::Map<const Eigen::Vector3f>(&data[3 * index(v, row, col)]);
  }
  bool foreground(int v, int row, int col, float threshold = kForegroundThreshold) const {
    return at(v, row, col).squaredNorm() > threshold * threshold;
  }
  std::size_t foreground_count() const;
};

}  // namespace echosight::completion
