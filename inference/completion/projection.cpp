#include "inference/completion/projection.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <limits>

namespace echosight::completion {

std::size_t MultiView::foreground_count() const {
  std::size_t n = 0;
  for (int v = 0; v < views; ++v)
    for (int r = 0; r < height; ++r)
      for (int c = 0; c < width; ++c) n += foreground(v, r, c) ? 1 : 0;
  return n;
}

namespace {

bool encodable(const Eigen::Vector3f& p) { return p.cwiseAbs().maxCoeff() <= 1.0f; }

// A z-buffer over views the caller owns (or, for the allocating tools, its own).
class ZBuffer {
 public:
  explicit ZBuffer(const ViewRig& rig)
      : own_views_(rig.height(), rig.width()),
        own_depth_(own_views_.pixel_count()),
        views_(&own_views_),
        depth_(own_depth_.data()) {
    clear();
  }
  ZBuffer(MultiView* views, float* depth) noexcept : views_(views), depth_(depth) { clear(); }
  // True when p became the pixel's point.
  bool offer(int v, int row, int col, float depth, const Eigen::Vector3f& p) noexcept {
    const std::size_t i = views_->index(v, row, col);
    if (!(depth < depth_[i])) return false;
    depth_[i] = depth;
    views_->at(v, row, col) = encode_xyz(p);
    return true;
  }
  MultiView take() { return std::move(own_views_); }

 private:
  void clear() noexcept {
    std::fill(views_->data.begin(), views_->data.end(), 0.0f);
    std::fill(depth_, depth_ + views_->pixel_count(), std::numeric_limits<float>::infinity());
  }
  MultiView own_views_;
  std::vector<float> own_depth_;
  MultiView* views_;
  float* depth_;
};

void splat_points(const ViewRig& rig, const Eigen::Vector3f* points, std::size_t n, int splat,
                  ZBuffer* zb, ProjectionStats* stats) noexcept {
  ProjectionStats s;
  for (std::size_t i = 0; i < n; ++i) {
    const Eigen::Vector3f& p = points[i];
    if (!encodable(p)) {
      ++s.dropped;
      continue;
    }
    for (int v = 0; v < ViewRig::kViews; ++v) {
      const PixelHit h = rig.project(v, p);
      if (!h.inside) continue;
      for (int dr = -splat; dr <= splat; ++dr)
        for (int dc = -splat; dc <= splat; ++dc) {
          const int r = h.row + dr, c = h.col + dc;
          if (r < 0 || c < 0 || r >= rig.height() || c >= rig.width()) continue;
          s.written += zb->offer(v, r, c, h.depth, p) ? 1 : 0;
        }
    }
  }
  if (stats) *stats = s;
}

}  // namespace

MultiView project_points(const ViewRig& rig, const std::vector<Eigen::Vector3f>& points, int splat,
                         ProjectionStats* stats) {
  ZBuffer zb(rig);
  splat_points(rig, points.data(), points.size(), splat, &zb, stats);
  return zb.take();
}

void project_points_into(const ViewRig& rig, const Eigen::Vector3f* points, std::size_t n,
                         int splat, MultiView* views, float* depth,
                         ProjectionStats* stats) noexcept {
  ZBuffer zb(views, depth);
  splat_points(rig, points, n, splat, &zb, stats);
}

MultiView project_mesh(const ViewRig& rig, const std::vector<Eigen::Vector3f>& vertices,
                       const std::vector<std::array<std::uint32_t, 3>>& faces,
                       ProjectionStats* stats) {
  ZBuffer zb(rig);
  ProjectionStats s;
  for (int v = 0; v < ViewRig::kViews; ++v) {
    const Camera& cam = rig.camera(v);
    for (const auto& f : faces) {
      const Eigen::Vector3f& a = vertices[f[0]];
      const Eigen::Vector3f& b = vertices[f[1]];
      const Eigen::Vector3f& c = vertices[f[2]];
      float da, db, dc;
      const Eigen::Vector2f pa = rig.image_coords(v, a, &da);
      const Eigen::Vector2f pb = rig.image_coords(v, b, &db);
      const Eigen::Vector2f pc = rig.image_coords(v, c, &dc);
      if (!(da > 1e-3f && db > 1e-3f && dc > 1e-3f)) continue;  // behind or at the camera
      // Pixel centres (col + 0.5, row + 0.5) inside the triangle's screen box.
      const float lo_c = std::min({pa.x(), pb.x(), pc.x()}),
                  hi_c = std::max({pa.x(), pb.x(), pc.x()});
      const float lo_r = std::min({pa.y(), pb.y(), pc.y()}),
                  hi_r = std::max({pa.y(), pb.y(), pc.y()});
      const int c0 = std::max(0, static_cast<int>(std::ceil(lo_c - 0.5f)));
      const int c1 = std::min(rig.width() - 1, static_cast<int>(std::floor(hi_c - 0.5f)));
      const int r0 = std::max(0, static_cast<int>(std::ceil(lo_r - 0.5f)));
      const int r1 = std::min(rig.height() - 1, static_cast<int>(std::floor(hi_r - 0.5f)));
      const Eigen::Vector3f e1 = b - a, e2 = c - a;
      for (int r = r0; r <= r1; ++r)
        for (int col = c0; col <= c1; ++col) {
          const Eigen::Vector3f d = rig.ray(v, static_cast<float>(col), static_cast<float>(r));
          const Eigen::Vector3f pv = d.cross(e2);
          const float det = e1.dot(pv);
          if (std::abs(det) < 1e-12f) continue;
          const float inv = 1.0f / det;
          const Eigen::Vector3f tv = cam.position - a;
          const float u = tv.dot(pv) * inv;
          if (u < 0.0f || u > 1.0f) continue;
          const Eigen::Vector3f qv = tv.cross(e1);
          const float w = d.dot(qv) * inv;
          if (w < 0.0f || u + w > 1.0f) continue;
          const float t = e2.dot(qv) * inv;
          if (!(t > 0.0f)) continue;
          const Eigen::Vector3f p = cam.position + t * d;
          if (!encodable(p)) {
            ++s.dropped;
            continue;
          }
          s.written += zb.offer(v, r, col, (p - cam.position).dot(cam.forward), p) ? 1 : 0;
        }
    }
  }
  if (stats) *stats = s;
  return zb.take();
}

}  // namespace echosight::completion
