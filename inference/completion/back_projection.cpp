#include "inference/completion/back_projection.h"

#include <algorithm>
#include <cmath>

namespace echosight::completion {

namespace {

void foreground_mask(const MultiView& views, int v, float threshold, std::uint8_t* mask) noexcept {
  const int h = views.height, w = views.width;
  for (int r = 0; r < h; ++r)
    for (int c = 0; c < w; ++c)
      mask[static_cast<std::size_t>(r) * w + c] = views.foreground(v, r, c, threshold) ? 1 : 0;
}

// One 3 x 3 erosion pass from `in` to `out`; pixels beyond the border count as background.
void erode_once(const std::uint8_t* in, std::uint8_t* out, int h, int w) noexcept {
  for (int r = 0; r < h; ++r)
    for (int c = 0; c < w; ++c) {
      const std::size_t i = static_cast<std::size_t>(r) * w + c;
      bool keep = in[i] != 0;
      for (int dr = -1; dr <= 1 && keep; ++dr)
        for (int dc = -1; dc <= 1 && keep; ++dc) {
          const int rr = r + dr, cc = c + dc;
          keep =
              rr >= 0 && cc >= 0 && rr < h && cc < w && in[static_cast<std::size_t>(rr) * w + cc];
        }
      out[i] = keep ? 1 : 0;
    }
}

// Mean distance of each point to its k nearest (the query left out), into mean_dist; the
// limit mean + sigma sd of those; knn has room for k.
double outlier_limit(const PointGrid& grid, const Eigen::Vector3f* pts, std::size_t n, int k,
                     float sigma, double* mean_dist, std::vector<float>* knn) noexcept {
  double sum = 0, sum2 = 0;
  for (std::size_t i = 0; i < n; ++i) {
    grid.k_nearest(pts[i], static_cast<std::size_t>(k), knn, static_cast<std::uint32_t>(i));
    double m = 0;
    for (float x : *knn) m += std::sqrt(static_cast<double>(x));
    m /= static_cast<double>(knn->size());
    mean_dist[i] = m;
    sum += m;
    sum2 += m * m;
  }
  const double nn = static_cast<double>(n);
  const double mu = sum / nn, sd = std::sqrt(std::max(0.0, sum2 / nn - mu * mu));
  return mu + static_cast<double>(sigma) * sd;
}

}  // namespace

std::vector<std::uint8_t> eroded_mask(const MultiView& views, int v, int passes) {
  const std::size_t n = static_cast<std::size_t>(views.height) * views.width;
  std::vector<std::uint8_t> mask(n), next(n);
  foreground_mask(views, v, kForegroundThreshold, mask.data());
  for (int pass = 0; pass < passes; ++pass) {
    erode_once(mask.data(), next.data(), views.height, views.width);
    mask.swap(next);
  }
  return mask;
}

std::vector<Eigen::Vector3f> remove_statistical_outliers(const std::vector<Eigen::Vector3f>& pts,
                                                         int k, float sigma, std::size_t* removed) {
  if (removed) *removed = 0;
  if (k <= 0 || pts.size() <= static_cast<std::size_t>(k)) return pts;
  const PointGrid grid(pts);
  std::vector<double> mean_dist(pts.size());
  std::vector<float> knn;
  knn.reserve(static_cast<std::size_t>(k));
  const double limit =
      outlier_limit(grid, pts.data(), pts.size(), k, sigma, mean_dist.data(), &knn);
  std::vector<Eigen::Vector3f> kept;
  kept.reserve(pts.size());
  for (std::size_t i = 0; i < pts.size(); ++i)
    if (mean_dist[i] <= limit) kept.push_back(pts[i]);
  if (removed) *removed = pts.size() - kept.size();
  return kept;
}

std::vector<Eigen::Vector3f> back_project(const MultiView& views, const BackProjectOptions& options,
                                          BackProjectStats* stats) {
  BackProjector bp(views.views, views.height, views.width, options);
  const std::size_t n = bp.run(views, stats);
  return std::vector<Eigen::Vector3f>(bp.points(), bp.points() + n);
}

BackProjector::BackProjector(int views, int height, int width, const BackProjectOptions& options,
                             std::size_t max_extra)
    : options_(options),
      rig_(height, width),
      max_extra_(max_extra),
      mask_(static_cast<std::size_t>(height) * width),
      next_(mask_.size()),
      silhouettes_(mask_.size() * static_cast<std::size_t>(views)),
      pts_(mask_.size() * static_cast<std::size_t>(views) + max_extra),
      kept_(pts_.size()),
      mean_dist_(pts_.size()),
      grid_(pts_.size()) {
  knn_.reserve(static_cast<std::size_t>(std::max(options.sor_k, 1)));
}

void BackProjector::erode(const MultiView& views, int v) noexcept {
  const std::uint8_t* sil = silhouettes_.data() + static_cast<std::size_t>(v) * mask_.size();
  std::copy(sil, sil + mask_.size(), mask_.begin());
  for (int pass = 0; pass < options_.erosion; ++pass) {
    erode_once(mask_.data(), next_.data(), views.height, views.width);
    mask_.swap(next_);
  }
}

bool BackProjector::seen_by_the_other_views(const Eigen::Vector3f& p, int v) const noexcept {
  const int h = rig_.height(), w = rig_.width();
  for (int u = 0; u < ViewRig::kViews; ++u) {
    if (u == v) continue;
    const PixelHit hit = rig_.project(u, p);
    if (!hit.inside) return false;
    const std::uint8_t* sil = silhouettes_.data() + static_cast<std::size_t>(u) * h * w;
    bool found = false;  // one pixel of slack: the silhouettes' own edges are uncertain
    for (int r = std::max(hit.row - 1, 0); r <= std::min(hit.row + 1, h - 1) && !found; ++r)
      for (int c = std::max(hit.col - 1, 0); c <= std::min(hit.col + 1, w - 1) && !found; ++c)
        found = sil[static_cast<std::size_t>(r) * w + c] != 0;
    if (!found) return false;
  }
  return true;
}

bool BackProjector::move_into_hull(Eigen::Vector3f* p, int v, int col, int row) const noexcept {
  const Camera& cam = rig_.camera(v);
  const Eigen::Vector3f ray = rig_.ray(v, static_cast<float>(col), static_cast<float>(row));
  const float at = (*p - cam.position).dot(ray);
  // The object lies in the unit sphere about the origin, at `distance` from each camera.
  const float near = rig_.distance() - 1.0f, far = rig_.distance() + 1.0f;
  const float step = 2.0f * rig_.distance() / static_cast<float>(std::max(rig_.height(), 1)) /
                     std::sqrt(8.0f);  // about a pixel's width at the origin's depth
  for (float d = step; d <= far - near; d += step)
    for (const float s : {at - d, at + d}) {
      if (s < near || s > far) continue;
      const Eigen::Vector3f q = cam.position + s * ray;
      if (q.squaredNorm() <= 1.0f && seen_by_the_other_views(q, v)) {
        *p = q;
        return true;
      }
    }
  return false;
}

std::size_t BackProjector::filter_outliers(std::size_t n, std::size_t* removed) noexcept {
  *removed = 0;
  const int k = options_.sor_k;
  if (k <= 0 || n <= static_cast<std::size_t>(k)) {
    std::copy(pts_.begin(), pts_.begin() + static_cast<std::ptrdiff_t>(n), kept_.begin());
    return n;
  }
  grid_.assign(pts_.data(), n);
  const double limit =
      outlier_limit(grid_, pts_.data(), n, k, options_.sor_sigma, mean_dist_.data(), &knn_);
  std::size_t m = 0;
  for (std::size_t i = 0; i < n; ++i)
    if (mean_dist_[i] <= limit) kept_[m++] = pts_[i];
  *removed = n - m;
  return m;
}

std::size_t BackProjector::run(const MultiView& views, BackProjectStats* stats,
                               const Eigen::Vector3f* extra, std::size_t n_extra) noexcept {
  BackProjectStats s;
  std::size_t n = 0;
  const bool consistency = options_.view_consistency && views.views == ViewRig::kViews;
  for (int v = 0; v < views.views; ++v)  // once: erosion and the consistency test read them
    foreground_mask(views, v, options_.threshold,
                    silhouettes_.data() + static_cast<std::size_t>(v) * mask_.size());
  for (int v = 0; v < views.views; ++v) {
    erode(views, v);
    const Camera& cam = rig_.camera(v);
    const std::uint8_t* sil = silhouettes_.data() + static_cast<std::size_t>(v) * mask_.size();
    for (int r = 0; r < views.height; ++r)
      for (int c = 0; c < views.width; ++c) {
        if (!sil[static_cast<std::size_t>(r) * views.width + c]) continue;
        ++s.foreground;
        if (!mask_[static_cast<std::size_t>(r) * views.width + c]) {
          ++s.eroded;
          continue;
        }
        Eigen::Vector3f p = decode_xyz(views.at(v, r, c));
        if (options_.on_ray) {
          const float depth = (p - cam.position).dot(cam.forward);
          if (!(depth > 0)) {  // behind the camera: no point on this pixel's ray
            ++s.outside;
            continue;
          }
          const Eigen::Vector3f ray = rig_.ray(v, static_cast<float>(c), static_cast<float>(r));
          p = cam.position + ray * (depth / ray.dot(cam.forward));
        }
        if (p.cwiseAbs().maxCoeff() > 1.0f) {  // not encodable: outside the views' frame
          ++s.outside;
          continue;
        }
        if (consistency && !seen_by_the_other_views(p, v)) {
          if (!options_.on_ray || !move_into_hull(&p, v, c, r)) {
            ++s.inconsistent;
            continue;
          }
          ++s.moved;
        }
        pts_[n++] = p;
      }
  }
  for (std::size_t i = 0; i < std::min(n_extra, max_extra_); ++i) pts_[n++] = extra[i];
  n = filter_outliers(n, &s.outliers);
  if (stats) *stats = s;
  return n;
}

}  // namespace echosight::completion
