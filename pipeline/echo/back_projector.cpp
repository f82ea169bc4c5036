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

void BackProjector::enable_rays(const float* start_px, const float* end_px) {
  ray_start_px_.reset(new float[static_cast<std::size_t>(beams_)]);
  ray_end_px_.reset(new float[static_cast<std::size_t>(beams_)]);
  std::copy(start_px, start_px + beams_, ray_start_px_.get());
  std::copy(end_px, end_px + beams_, ray_end_px_.get());
}

namespace {
void store(const Eigen::Vector3d& p, float* dst) noexcept {
  dst[0] = static_cast<float>(p.x());
  dst[1] = static_cast<float>(p.y());
  dst[2] = static_cast<float>(p.z());
}
}  // namespace

std::uint32_t BackProjector::rays(const Echo* echoes, std::uint32_t n,
                                  const Eigen::Affine3d& image_to_base, const PointXYZI* points,
                                  BeamRay* out) const noexcept {
  // Echoes come in beam order (EchoFilter::process), one per beam at most; points[k] is the
  // k-th echo that project() kept (those of beams in this geometry), so they walk together.
  std::uint32_t e = 0, k = 0, m = 0;
  for (int b = 0; b < beams_; ++b) {
    while (e < n && echoes[e].beam < b) {
      if (echoes[e].beam < beams_) ++k;
      ++e;
    }
    if (ray_start_px_[b] > ray_end_px_[b]) continue;
    BeamRay& r = out[m++];
    store(image_to_base * (start_image_[b] + static_cast<double>(ray_start_px_[b]) * dir_image_[b]),
          r.start);
    if (e < n && echoes[e].beam == b) {
      const PointXYZI& p = points[k];
      r.end[0] = p.x;
      r.end[1] = p.y;
      r.end[2] = p.z;
      r.hit = 1;
    } else {
      store(image_to_base * (start_image_[b] + static_cast<double>(ray_end_px_[b]) * dir_image_[b]),
            r.end);
      r.hit = 0;
    }
  }
  return m;
}

std::uint32_t BackProjector::project(const EchoBatchMsg& batch, PointBatchMsg* out) noexcept {
  const FrameHeader& h = batch.header;
  const Eigen::Isometry3d pose =
      isometry_from(h.tracked_to_base_position_m, h.tracked_to_base_xyzw);
  out->header = h;
  out->header.count = project(batch.echoes, h.count, pose, out->points);
  out->ray_count =
      rays_enabled() ? rays(batch.echoes, h.count, pose * image_to_flange_, out->points, out->rays)
                     : 0;
  return out->header.count;
}

}  // namespace echosight
