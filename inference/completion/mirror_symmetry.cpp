#include "inference/completion/mirror_symmetry.h"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>

namespace echosight::completion {

Eigen::Vector3f reflect(const Eigen::Vector3f& p, const SymmetryPlane& plane) {
  return p - 2.0f * (plane.normal.dot(p) - plane.offset) * plane.normal;
}

MirrorSearch::MirrorSearch(const MirrorOptions& o, std::size_t max_points)
    : options_(o),
      max_points_(max_points),
      per_direction_(static_cast<std::size_t>(std::max(0, o.directions)) + 3),
      sub_(2 * std::max<std::size_t>(1, o.subsample) + 1),
      grid_(std::max<std::size_t>(1, max_points)) {
  // Vertical: the half-circle. Otherwise a Fibonacci upper half-sphere; the input's principal
  // axes, which depend on the points, are three more candidates in find().
  const float pi = 3.14159265f, golden = pi * (3.0f - std::sqrt(5.0f));
  for (int i = 0; i < o.directions; ++i) {
    if (o.vertical) {
      const float a = pi * static_cast<float>(i) / static_cast<float>(o.directions);
      normals_.emplace_back(std::cos(a), std::sin(a), 0.0f);
    } else {
      const float z = 1.0f - (static_cast<float>(i) + 0.5f) / static_cast<float>(o.directions);
      const float r = std::sqrt(std::max(0.0f, 1.0f - z * z)), phi = golden * static_cast<float>(i);
      normals_.emplace_back(r * std::cos(phi), r * std::sin(phi), z);
    }
  }
}

// Minus the share of the subsample whose reflection moves by more than 2 tau (a plane through a
// flat object maps it onto itself: that is no evidence) and lands within tau of the cloud.
// Landing in empty space is not penalised: that is where the missing part is.
// `beat`: the cost to beat. Once the points left cannot lift the support above it the answer
// is infinity - a plane that would lose anyway - which leaves every comparison `cost < beat`,
// and so the search's result, as without the shortcut.
float MirrorSearch::cost(const SymmetryPlane& plane, float tau, float beat) const noexcept {
  const std::size_t n = sub_.size();
  const long need = std::isfinite(beat) ? std::lround(-beat * static_cast<float>(n)) : -1;
  long support = 0;
  for (std::size_t i = 0; i < n; ++i) {
    if (support + static_cast<long>(n - i) <= need) return std::numeric_limits<float>::infinity();
    const Eigen::Vector3f q = reflect(sub_[i], plane);
    if ((q - sub_[i]).squaredNorm() > 4 * tau * tau && grid_.any_within(q, tau * tau)) ++support;
  }
  if (support <= need) return std::numeric_limits<float>::infinity();
  return -static_cast<float>(support) / static_cast<float>(n);
}

SymmetryPlane MirrorSearch::find(const Eigen::Vector3f* points, std::size_t n) noexcept {
  SymmetryPlane best;
  find_candidates(points, n, &best, 1);
  return best;
}

std::size_t MirrorSearch::find_candidates(const Eigen::Vector3f* points, std::size_t n,
                                          SymmetryPlane* out, std::size_t k) noexcept {
  n = std::min(n, max_points_);
  if (n < 2 || k == 0) {
    if (k > 0) out[0] = SymmetryPlane{};
    return k > 0 ? 1 : 0;
  }
  Eigen::Vector3f centroid = Eigen::Vector3f::Zero(), lo = points[0], hi = points[0];
  for (std::size_t i = 0; i < n; ++i) {
    centroid += points[i];
    lo = lo.cwiseMin(points[i]);
    hi = hi.cwiseMax(points[i]);
  }
  centroid /= static_cast<float>(n);
  Eigen::Matrix3f cov = Eigen::Matrix3f::Zero();
  for (std::size_t i = 0; i < n; ++i)
    cov += (points[i] - centroid) * (points[i] - centroid).transpose();
  cov /= static_cast<float>(n);
  const float rms = std::sqrt(std::max(cov.trace(), 1e-12f));
  const float tau = 0.02f * (hi - lo).norm();
  const MirrorOptions& o = options_;

  // An even stride gives fewer than 2 x subsample points: within the capacity sub_ was given.
  sub_.clear();
  const std::size_t step = std::max<std::size_t>(1, n / std::max<std::size_t>(1, o.subsample));
  for (std::size_t i = 0; i < n && sub_.size() < sub_.capacity(); i += step)
    sub_.push_back(points[i]);
  grid_.assign(points, n);

  // Coarse: each candidate normal's best offset. With k = 1 only the overall best matters, so
  // a plane has to beat that (a direction none of whose planes does keeps cost infinity);
  // otherwise its direction's best so far.
  std::size_t dirs = 0;
  float overall = std::numeric_limits<float>::infinity();
  auto sweep_offsets = [&](const Eigen::Vector3f& normal) {
    SymmetryPlane& best = per_direction_[dirs++];
    best = SymmetryPlane{normal, 0, std::numeric_limits<float>::infinity()};
    for (int j = 0; j < o.offsets; ++j) {
      const float t = o.offsets > 1 ? -1.0f + 2.0f * static_cast<float>(j) / (o.offsets - 1) : 0;
      SymmetryPlane c{normal, normal.dot(centroid) + t * o.max_offset * rms, 0};
      c.cost = cost(c, tau, k == 1 ? std::min(overall, best.cost) : best.cost);
      if (c.cost < best.cost) best = c;
    }
    overall = std::min(overall, best.cost);
  };
  if (!o.vertical) {
    const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3f> eig(cov);
    for (int a = 0; a < 3; ++a) sweep_offsets(eig.eigenvectors().col(a).normalized());
  }
  for (const auto& normal : normals_) sweep_offsets(normal);
  // The k best directions, each at least 15 deg from those taken before it (a plane's
  // neighbouring directions score nearly as well), lowest cost first, ties in search order.
  std::size_t found = 0;
  for (; found < k; ++found) {
    const SymmetryPlane* pick = nullptr;
    for (std::size_t d = 0; d < dirs; ++d) {
      const SymmetryPlane& c = per_direction_[d];
      bool near_taken = false;
      for (std::size_t j = 0; j < found && !near_taken; ++j)
        near_taken = std::abs(c.normal.dot(out[j].normal)) > 0.966f;
      if (!near_taken && (!pick || c.cost < pick->cost)) pick = &c;
    }
    if (!pick) break;
    out[found] = *pick;
  }
  for (std::size_t j = 0; j < found; ++j) out[j] = refine(out[j], rms, tau);
  return found;
}

SymmetryPlane MirrorSearch::refine(SymmetryPlane best, float rms, float tau) const noexcept {
  const MirrorOptions& o = options_;
  // Local refinement: shrinking perturbations of the normal and offset around the winner.
  float angle = 0.15f, shift = o.max_offset * rms / static_cast<float>(std::max(1, o.offsets - 1));
  for (int round = 0; round < 4; ++round, angle *= 0.5f, shift *= 0.5f) {
    const SymmetryPlane centre = best;
    // Vertical planes turn about z only.
    const Eigen::Vector3f u = o.vertical ? Eigen::Vector3f(-centre.normal.y(), centre.normal.x(), 0)
                                         : centre.normal.unitOrthogonal();
    const Eigen::Vector3f w = o.vertical ? Eigen::Vector3f::Zero() : centre.normal.cross(u);
    for (int a = -1; a <= 1; ++a)
      for (int b = o.vertical ? 0 : -1; b <= (o.vertical ? 0 : 1); ++b)
        for (int s = -1; s <= 1; ++s) {
          const Eigen::Vector3f normal =
              (centre.normal + angle * (static_cast<float>(a) * u + static_cast<float>(b) * w))
                  .normalized();
          SymmetryPlane c{normal, centre.offset + static_cast<float>(s) * shift, 0};
          c.cost = cost(c, tau, best.cost);
          if (c.cost < best.cost) best = c;
        }
  }
  return best;
}

SymmetryPlane best_symmetry_plane(const std::vector<Eigen::Vector3f>& points,
                                  const MirrorOptions& o) {
  return MirrorSearch(o, points.size()).find(points.data(), points.size());
}

std::vector<Eigen::Vector3f> mirror_complete(const std::vector<Eigen::Vector3f>& points,
                                             const MirrorOptions& options, SymmetryPlane* plane) {
  const SymmetryPlane p = best_symmetry_plane(points, options);
  std::vector<Eigen::Vector3f> out = points;
  out.reserve(points.size() * 2);
  for (const auto& x : points) out.push_back(reflect(x, p));
  if (plane) *plane = p;
  return out;
}

}  // namespace echosight::completion
