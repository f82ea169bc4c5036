#include "pipeline/echo/back_projector.h"

#include "pipeline/geometry/rigid.h"

namespace echosight {

BackProjector::BackProjector(const FanGeometry& fan, int beams,
                             const Eigen::Affine3d& image_to_probe,
                             const Eigen::Isometry3d& probe_to_flange)
    : beams_(beams),
      image_to_flange_(probe_to_flange * image_to_probe),
      start_image_(new Eigen::Vector3d[static_cast<std::size_t>(beams)]),
      dir_image_(new Eigen::Vector3d[static_cast<std::size_t>(beams)]) {
  for (int b = 0; b < beams; ++b) {
    double sx, sy, dx, dy;
    fan.beam(b, beams, &sx, &sy, &dx, &dy);
    start_image_[b] = Eigen::Vector3d(sx, sy, 0.0);
    dir_image_[b] = Eigen::Vector3d(dx, dy, 0.0);
  }
}

std::uint32_t BackProjector::project(const Echo* echoes, std::uint32_t n,
                                     const Eigen::Isometry3d& flange_to_base,
                                     PointXYZI* out) noexcept {
  const Eigen::Affine3d image_to_base = flange_to_base * image_to_flange_;
  const Eigen::Matrix3d m = image_to_base.linear();
  const Eigen::Vector3d t = image_to_base.translation();
  std::uint32_t k = 0;
  for (std::uint32_t i = 0; i < n; ++i) {
    const Echo& e = echoes[i];
    if (e.beam >= beams_) continue;  // not from this geometry: never index out of the tables
    const Eigen::Vector3d p_image =
        start_image_[e.beam] + static_cast<double>(e.range_px) * dir_image_[e.beam];
    const Eigen::Vector3d p = m * p_image + t;
    out[k].x = static_cast<float>(p.x());
    out[k].y = static_cast<float>(p.y());
    out[k].z = static_cast<float>(p.z());
    out[k].intensity = e.intensity;
    ++k;
  }
  return k;
}

std::uint32_t BackProjector::project(const EchoBatchMsg& batch, PointBatchMsg* out) noexcept {
  const FrameHeader& h = batch.header;
  const Eigen::Isometry3d pose = isometry_from(h.tracked_to_base_position_m, h.tracked_to_base_xyzw);
  out->header = h;
  out->header.count = project(batch.echoes, h.count, pose, out->points);
  return out->header.count;
}

}  // namespace echosight
