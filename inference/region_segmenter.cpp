#include "inference/region_segmenter.h"

#include "inference/dataset/scene.h"

namespace echosight::seg {

RegionSegmenter::RegionSegmenter(std::unique_ptr<PointNetKernel> kernel, std::size_t max_points)
    : kernel_(std::move(kernel)),
      max_points_(max_points),
      fps_(max_points),
      picks_(PointNetKernel::kPoints),
      nearest_(max_points),
      sample_xyz_(3 * PointNetKernel::kPoints),
      logits_(PointNetKernel::kPoints * static_cast<std::size_t>(kernel_->spec().classes)),
      sample_labels_(PointNetKernel::kPoints) {}

bool RegionSegmenter::segment(const float* xyz, std::size_t n, std::uint8_t* labels) noexcept {
  if (n == 0 || n > max_points_) return false;
  if (!fps_.sample(xyz, n, PointNetKernel::kPoints, 0, picks_.data(), nearest_.data()))
    return false;
  for (std::size_t j = 0; j < PointNetKernel::kPoints; ++j)
    for (std::size_t a = 0; a < 3; ++a) sample_xyz_[3 * j + a] = xyz[3 * picks_[j] + a];
  float centre[3], scale;
  normalise_cloud(sample_xyz_.data(), PointNetKernel::kPoints, centre, &scale);
  kernel_->run(sample_xyz_.data(), logits_.data());
  kernel_->labels(logits_.data(), sample_labels_.data());
  for (std::size_t i = 0; i < n; ++i) labels[i] = sample_labels_[nearest_[i]];
  return true;
}

}  // namespace echosight::seg
