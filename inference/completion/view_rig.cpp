#include "inference/completion/view_rig.h"

#include <Eigen/Geometry>
#include <cmath>

namespace echosight::completion {

ViewRig::ViewRig(int height, int width, float distance)
    : height_(height), width_(width), distance_(distance) {
  tan_half_ = 1.0f / std::sqrt(distance * distance - 1.0f);
  const float dirs[kViews][3] = {{1, 1, 1}, {1, -1, -1}, {-1, 1, -1}, {-1, -1, 1}};
  for (int v = 0; v < kViews; ++v) {
    Camera& c = cameras_[static_cast<std::size_t>(v)];
    const Eigen::Vector3f d = Eigen::Vector3f(dirs[v][0], dirs[v][1], dirs[v][2]).normalized();
    c.position = distance * d;
    c.forward = -d;
    // World z projected on the image plane is "up"; no camera looks along z (|d.z| = 1/sqrt 3).
    c.right = c.forward.cross(Eigen::Vector3f::UnitZ()).normalized();
    c.up = c.right.cross(c.forward);
  }
}

Eigen::Vector2f ViewRig::image_coords(int v, const Eigen::Vector3f& p,
                                      float* depth) const noexcept {
  const Camera& c = camera(v);
  const Eigen::Vector3f q = p - c.position;
  const float z = q.dot(c.forward);
  *depth = z;
  const float x = q.dot(c.right) / (z * tan_half_), y = q.dot(c.up) / (z * tan_half_);
  return {(x + 1.0f) * 0.5f * static_cast<float>(width_),
          (1.0f - y) * 0.5f * static_cast<float>(height_)};
}

PixelHit ViewRig::project(int v, const Eigen::Vector3f& p) const noexcept {
  PixelHit h;
  const Eigen::Vector2f uv = image_coords(v, p, &h.depth);
  if (!(h.depth > 1e-6f)) return h;
  const float cf = std::floor(uv.x()), rf = std::floor(uv.y());
  if (!(cf >= 0 && cf < static_cast<float>(width_) && rf >= 0 && rf < static_cast<float>(height_)))
    return h;
  h.col = static_cast<int>(cf);
  h.row = static_cast<int>(rf);
  h.inside = true;
  return h;
}

Eigen::Vector3f ViewRig::ray(int v, float col, float row) const noexcept {
  const Camera& c = camera(v);
  const float x = ((col + 0.5f) / static_cast<float>(width_)) * 2.0f - 1.0f;
  const float y = 1.0f - ((row + 0.5f) / static_cast<float>(height_)) * 2.0f;
  return (c.forward + x * tan_half_ * c.right + y * tan_half_ * c.up).normalized();
}

}  // namespace echosight::completion
