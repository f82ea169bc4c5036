#pragma once
// BackProjector: echoes (beam, range in pixels) -> points in the base frame, metres.
//   p_base = FlangeToBase * ProbeToFlange * ImageToProbe * p_image   (the paper's p = R p + t)
// ImageToFlange is folded once at construction; per frame one 3x4 product with the pose, then
// per echo start_b + r * dir_b with each beam's start and direction pre-mapped for the frame.
// With rays enabled (enable_rays, for the evidence map's carving), project(batch) also writes
// one BeamRay per searched beam: from its search start to its echo, or to its search end.
// Contract: construction and enable_rays allocate the per-beam tables; project() allocates
// nothing, noexcept.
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
  // Per beam, the searched range along it (pixels, as Echo::range_px); start > end: the beam
  // searches nothing and gets no ray.
  void enable_rays(const float* start_px, const float* end_px);
  bool rays_enabled() const { return ray_start_px_ != nullptr; }

 private:
  int beams_;
  Eigen::Affine3d image_to_flange_;
  std::unique_ptr<Eigen::Vector3d[]> start_image_;  // per beam, image pixels (z = 0)
  std::unique_ptr<Eigen::Vector3d[]> dir_image_;
  std::unique_ptr<float[]> ray_start_px_, ray_end_px_;  // per beam, with rays enabled
  std::uint32_t rays(const Echo* echoes, std::uint32_t n, const Eigen::Affine3d& image_to_base,
                     const PointXYZI* points, BeamRay* out) const noexcept;
};

}  // namespace echosight
