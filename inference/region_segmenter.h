#pragma once
// One segmentation of a region of interest, the compute step of the budgeted worker (issue #6):
// farthest point sampling of kPoints points (first pick: the region's point 0), the dataset's
// normalisation (centre, unit sphere), the PointNet kernel, and every region point labelled with
// the label of its nearest sampled point (which FPS yields for free).
//
// For the worker (not built here; its thread, time budget, snapshot cropping and DDS publishing
// come with the DDS issue): construct at start-up with the region's maximum point count, then per
// cycle call segment() on the cropped region and publish `labels` (and the points whose label is
// an object class) - segment() is noexcept, allocates nothing and takes no locks.
#include <cstdint>
#include <memory>
#include <vector>

#include "inference/fps.h"
#include "inference/kernel/pointnet_kernel.h"

namespace echosight::seg {

class RegionSegmenter {
 public:
  RegionSegmenter(std::unique_ptr<PointNetKernel> kernel, std::size_t max_points);

  // xyz: n region points (interleaved, metres); labels: n outputs (SegClass). False when n == 0
  // or n > max_points (nothing written). Regions with fewer than kPoints points are sampled with
  // repeats (FPS semantics, fps.h).
  [[nodiscard]] bool segment(const float* xyz, std::size_t n, std::uint8_t* labels) noexcept;

  // The last call's sampled points (normalised) and their labels.
  const float* sampled_xyz() const noexcept { return sample_xyz_.data(); }
  const std::uint8_t* sampled_labels() const noexcept { return sample_labels_.data(); }
  const PointNetKernel& kernel() const noexcept { return *kernel_; }

 private:
  std::unique_ptr<PointNetKernel> kernel_;
  std::size_t max_points_;
  FarthestPointSampler fps_;
  std::vector<std::uint32_t> picks_, nearest_;
  std::vector<float> sample_xyz_, logits_;
  std::vector<std::uint8_t> sample_labels_;
};

}  // namespace echosight::seg
