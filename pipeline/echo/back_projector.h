#pragma once
// BackProjector: echoes (beam, range in pixels) -> points in the base frame, metres.
//   p_base = FlangeToBase * ProbeToFlange * ImageToProbe * p_image   (the paper's p = R p + t)
// ImageToFlange is folded once at construction; per frame one 3x4 product with the pose, then
// per echo start_b + r * dir_b with each beam's start and direction pre-mapped for the frame.
// Contract: construction allocates the per-beam tables; project() allocates nothing, noexcept.
#include <Eigen/Geometry>
#include <memory>

#include "pipeline/geometry/fan_geometry.h"
#include "pipeline/messages/echo_batch_msg.h"
#include "pipeline/messages/point_batch_msg.h"

namespace echosight {

class BackProjector {
 public:
  BackProjector(const FanGeometry& fan, int beams, const Eigen::Affine3d& image_to_probe,
                const Eigen::Isometry3d& probe_to_flange);
  // Fills out->points[0..n) from batch (pose from the batch); returns n.
  std::uint32_t project(const EchoBatchMsg& batch, PointBatchMsg* out) noexcept;
  std::uint32_t project(const Echo* echoes, std::uint32_t n,
                        const Eigen::Isometry3d& flange_to_base, PointXYZI* out) noexcept;
  const Eigen::Affine3d& image_to_flange() const { return image_to_flange_; }

 private:
  int beams_;
  Eigen::Affine3d image_to_flange_;
  std::unique_ptr<Eigen::Vector3d[]> start_image_;  // per beam, image pixels (z = 0)
  std::unique_ptr<Eigen::Vector3d[]> dir_image_;
};

}  // namespace echosight
