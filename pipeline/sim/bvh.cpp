#include "pipeline/sim/bvh.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

namespace echosight {

namespace {
constexpr double kInfinity = std::numeric_limits<double>::infinity();
constexpr int kBins = 16;
constexpr int kMaxDepth = 60;
constexpr int kStack = 64;
constexpr std::uint32_t kLeafSize = 4;

double area(const Eigen::AlignedBox3d& b) {
  if (b.isEmpty()) return 0;
  const Eigen::Vector3d e = b.max() - b.min();
  return 2 * (e.x() * e.y() + e.y() * e.z() + e.z() * e.x());
}

// Closest point on triangle (a, b, c) to p (C. Ericson, Real-Time Collision Detection, 5.1.5).
Eigen::Vector3d closest_on_triangle(const Eigen::Vector3d& p, const Eigen::Vector3d& a,
                                    const Eigen::Vector3d& b, const Eigen::Vector3d& c) {
  const Eigen::Vector3d ab = b - a, ac = c - a, ap = p - a;
  const double d1 = ab.dot(ap), d2 = ac.dot(ap);
  if (d1 <= 0 && d2 <= 0) return a;
  const Eigen::Vector3d bp = p - b;
  const double d3 = ab.dot(bp), d4 = ac.dot(bp);
  if (d3 >= 0 && d4 <= d3) return b;
  const double vc = d1 * d4 - d3 * d2;
  if (vc <= 0 && d1 >= 0 && d3 <= 0) return a + d1 / (d1 - d3) * ab;
  const Eigen::Vector3d cp = p - c;
  const double d5 = ab.dot(cp), d6 = ac.dot(cp);
  if (d6 >= 0 && d5 <= d6) return c;
  const double vb = d5 * d2 - d1 * d6;
  if (vb <= 0 && d2 >= 0 && d6 <= 0) return a + d2 / (d2 - d6) * ac;
  const double va = d3 * d6 - d5 * d4;
  if (va <= 0 && (d4 - d3) >= 0 && (d5 - d6) >= 0)
    return b + (d4 - d3) / ((d4 - d3) + (d5 - d6)) * (c - b);
  const double denom = 1.0 / (va + vb + vc);
  return a + ab * (vb * denom) + ac * (vc * denom);
}
}  // namespace

Bvh::Bvh(const TriangleMesh& mesh) {
  const std::size_t n = mesh.faces.size();
  if (n == 0) throw std::invalid_argument("bvh: mesh has no faces");
  if (n >= (1u << 31)) throw std::invalid_argument("bvh: too many faces");
  std::vector<Eigen::AlignedBox3d> boxes(n);
  std::vector<Eigen::Vector3d> centroids(n);
  bounds_.setEmpty();
  for (std::size_t i = 0; i < n; ++i) {
    boxes[i].setEmpty();
    for (const std::uint32_t k : mesh.faces[i]) {
      if (k >= mesh.vertices.size())
        throw std::invalid_argument("bvh: face " + std::to_string(i) +
                                    " refers to a missing vertex");
      if (!mesh.vertices[k].allFinite())
        throw std::invalid_argument("bvh: vertex " + std::to_string(k) + " is not finite");
      boxes[i].extend(mesh.vertices[k]);
    }
    centroids[i] = boxes[i].center();
    bounds_.extend(boxes[i]);
  }
  std::vector<std::uint32_t> idx(n);
  for (std::size_t i = 0; i < n; ++i) idx[i] = static_cast<std::uint32_t>(i);
  nodes_.reserve(2 * n);
  nodes_.push_back(Node{});
  build(idx, 0, static_cast<std::uint32_t>(n), boxes, centroids, 0);
  tris_.resize(n);
  for (std::size_t i = 0; i < n; ++i) {
    const auto& f = mesh.faces[idx[i]];
    const Eigen::Vector3d& a = mesh.vertices[f[0]];
    tris_[i] = {a, mesh.vertices[f[1]] - a, mesh.vertices[f[2]] - a, idx[i]};
  }
  nodes_.shrink_to_fit();
}

// Builds the subtree of idx[begin, end) into node 0 and its descendants, with an explicit job
// list instead of recursion; children are reserved in pairs so they stay adjacent.
void Bvh::build(std::vector<std::uint32_t>& idx, std::uint32_t begin, std::uint32_t end,
                const std::vector<Eigen::AlignedBox3d>& boxes,
                const std::vector<Eigen::Vector3d>& centroids, int depth) {
  struct Job {
    std::uint32_t node, begin, end;
    int depth;
  };
  std::vector<Job> jobs;
  jobs.push_back({0, begin, end, depth});
  while (!jobs.empty()) {
    const Job j = jobs.back();
    jobs.pop_back();
    depth_ = std::max(depth_, j.depth);
    Eigen::AlignedBox3d box, cbox;
    box.setEmpty();
    cbox.setEmpty();
    for (std::uint32_t i = j.begin; i < j.end; ++i) {
      box.extend(boxes[idx[i]]);
      cbox.extend(centroids[idx[i]]);
    }
    Node& nd = nodes_[j.node];
    for (int k = 0; k < 3; ++k) {
      nd.lo[k] = box.min()[k];
      nd.hi[k] = box.max()[k];
    }
    const std::uint32_t count = j.end - j.begin;
    auto make_leaf = [&] {
      nodes_[j.node].first = j.begin;
      nodes_[j.node].count = count;
    };
    if (count <= kLeafSize || j.depth >= kMaxDepth) {
      make_leaf();
      continue;
    }
    // Binned SAH over the three axes.
    double best_cost = kInfinity;
    int best_axis = -1, best_split = 0;
    for (int axis = 0; axis < 3; ++axis) {
      const double lo = cbox.min()[axis], ext = cbox.max()[axis] - lo;
      if (!(ext > 0)) continue;
      Eigen::AlignedBox3d bb[kBins];
      std::uint32_t bn[kBins] = {0};
      for (auto& b : bb) b.setEmpty();
      for (std::uint32_t i = j.begin; i < j.end; ++i) {
        const int b =
            std::min(kBins - 1, static_cast<int>((centroids[idx[i]][axis] - lo) / ext * kBins));
        bb[b].extend(boxes[idx[i]]);
        ++bn[b];
      }
      double right_area[kBins];
      std::uint32_t right_n[kBins];
      Eigen::AlignedBox3d acc;
      acc.setEmpty();
      std::uint32_t an = 0;
      for (int b = kBins - 1; b > 0; --b) {
        acc.extend(bb[b]);
        an += bn[b];
        right_area[b] = area(acc);
        right_n[b] = an;
      }
      acc.setEmpty();
      an = 0;
      for (int s = 1; s < kBins; ++s) {
        acc.extend(bb[s - 1]);
        an += bn[s - 1];
        if (an == 0 || right_n[s] == 0) continue;
        const double cost = area(acc) * an + right_area[s] * right_n[s];
        if (cost < best_cost) {
          best_cost = cost;
          best_axis = axis;
          best_split = s;
        }
      }
    }
    std::uint32_t mid;
    if (best_axis < 0) {
      // All centroids coincide: split by count (a leaf would be unbounded).
      mid = j.begin + count / 2;
    } else {
      const double leaf_cost = area(box) * count;
      if (best_cost >= leaf_cost && count <= 16) {
        make_leaf();
        continue;
      }
      const double lo = cbox.min()[best_axis], ext = cbox.max()[best_axis] - lo;
      auto* it = std::partition(idx.data() + j.begin, idx.data() + j.end, [&](std::uint32_t t) {
        const int b =
            std::min(kBins - 1, static_cast<int>((centroids[t][best_axis] - lo) / ext * kBins));
        return b < best_split;
      });
      mid = static_cast<std::uint32_t>(it - idx.data());
      if (mid == j.begin || mid == j.end) mid = j.begin + count / 2;
    }
    const auto left = static_cast<std::uint32_t>(nodes_.size());
    nodes_.push_back(Node{});
    nodes_.push_back(Node{});
    nodes_[j.node].first = left;
    nodes_[j.node].count = 0;
    jobs.push_back({left, j.begin, mid, j.depth + 1});
    jobs.push_back({left + 1, mid, j.end, j.depth + 1});
  }
}

namespace {
inline bool slab(const double* lo, const double* hi, const Eigen::Vector3d& o,
                 const Eigen::Vector3d& inv, double t0, double t1, double* t_enter) {
  for (int k = 0; k < 3; ++k) {
    double a = (lo[k] - o[k]) * inv[k], b = (hi[k] - o[k]) * inv[k];
    if (a > b) std::swap(a, b);
    t0 = a > t0 ? a : t0;
    t1 = b < t1 ? b : t1;
  }
  *t_enter = t0;
  return t0 <= t1;
}

inline Eigen::Vector3d safe_inverse(const Eigen::Vector3d& d) {
  Eigen::Vector3d inv;
  for (int k = 0; k < 3; ++k) inv[k] = d[k] != 0 ? 1.0 / d[k] : std::copysign(1e300, d[k]);
  return inv;
}
}  // namespace

// Moller-Trumbore: barycentric (u, v) and ray parameter t of the ray's crossing of the
// triangle's plane; false when the ray is parallel to it. Callers apply their own edge rules.
bool Bvh::ray_triangle(const Tri& tr, const Eigen::Vector3d& o, const Eigen::Vector3d& d, double* u,
                       double* v, double* t) noexcept {
  const Eigen::Vector3d p = d.cross(tr.e2);
  const double det = tr.e1.dot(p);
  if (det == 0) return false;
  const double id = 1.0 / det;
  const Eigen::Vector3d s = o - tr.v0;
  const Eigen::Vector3d q = s.cross(tr.e1);
  *u = s.dot(p) * id;
  *v = d.dot(q) * id;
  *t = tr.e2.dot(q) * id;
  return true;
}

bool Bvh::intersect(const Eigen::Vector3d& o, const Eigen::Vector3d& d, double t_min, double t_max,
                    BvhHit* hit) const noexcept {
  if (nodes_.empty()) return false;
  const Eigen::Vector3d inv = safe_inverse(d);
  std::uint32_t stack[kStack];
  int sp = 0;
  double best = t_max;
  bool found = false;
  double te;
  if (!slab(nodes_[0].lo, nodes_[0].hi, o, inv, t_min, best, &te)) return false;
  std::uint32_t cur = 0;
  for (;;) {
    const Node& nd = nodes_[cur];
    if (nd.count > 0) {
      for (std::uint32_t i = nd.first; i < nd.first + nd.count; ++i) {
        const Tri& tr = tris_[i];
        double u, v, t;
        if (!ray_triangle(tr, o, d, &u, &v, &t)) continue;
        if (u < -1e-12 || u > 1 + 1e-12 || v < -1e-12 || u + v > 1 + 1e-12) continue;
        if (t < t_min || t > best) continue;
        best = t;
        found = true;
        hit->t = t;
        hit->face = tr.face;
        hit->u = u;
        hit->v = v;
      }
    } else {
      const std::uint32_t l = nd.first, r = nd.first + 1;
      double tl, tr;
      const bool hl = slab(nodes_[l].lo, nodes_[l].hi, o, inv, t_min, best, &tl);
      const bool hr = slab(nodes_[r].lo, nodes_[r].hi, o, inv, t_min, best, &tr);
      if (hl && hr) {
        const bool left_first = tl <= tr;
        if (sp < kStack) stack[sp++] = left_first ? r : l;
        cur = left_first ? l : r;
        continue;
      }
      if (hl || hr) {
        cur = hl ? l : r;
        continue;
      }
    }
    // Pop, skipping subtrees that start beyond the best hit.
    bool next = false;
    while (sp > 0) {
      const std::uint32_t c = stack[--sp];
      if (slab(nodes_[c].lo, nodes_[c].hi, o, inv, t_min, best, &te)) {
        cur = c;
        next = true;
        break;
      }
    }
    if (!next) break;
  }
  return found;
}

int Bvh::crossings(const Eigen::Vector3d& o, const Eigen::Vector3d& d) const noexcept {
  if (nodes_.empty()) return 0;
  const Eigen::Vector3d inv = safe_inverse(d);
  std::uint32_t stack[kStack];
  int sp = 0, n = 0;
  stack[sp++] = 0;
  double te;
  while (sp > 0) {
    const Node& nd = nodes_[stack[--sp]];
    if (!slab(nd.lo, nd.hi, o, inv, 0.0, kInfinity, &te)) continue;
    if (nd.count > 0) {
      for (std::uint32_t i = nd.first; i < nd.first + nd.count; ++i) {
        double u, v, t;
        if (!ray_triangle(tris_[i], o, d, &u, &v, &t)) continue;
        // Half-open edges so a crossing through a shared edge counts once.
        if (u < 0 || u >= 1 || v < 0 || u + v >= 1) continue;
        if (t > 0) ++n;
      }
    } else if (sp + 2 <= kStack) {
      stack[sp++] = nd.first;
      stack[sp++] = nd.first + 1;
    }
  }
  return n;
}

double Bvh::closest(const Eigen::Vector3d& p, double max_dist, std::uint32_t* face,
                    Eigen::Vector3d* point) const noexcept {
  if (nodes_.empty()) return kInfinity;
  auto box_d2 = [&](const Node& nd) {
    double s = 0;
    for (int k = 0; k < 3; ++k) {
      const double e = std::max({nd.lo[k] - p[k], 0.0, p[k] - nd.hi[k]});
      s += e * e;
    }
    return s;
  };
  double best2 = max_dist * max_dist;
  bool found = false;
  std::uint32_t stack[kStack];
  int sp = 0;
  stack[sp++] = 0;
  while (sp > 0) {
    const Node& nd = nodes_[stack[--sp]];
    if (box_d2(nd) >= best2) continue;
    if (nd.count > 0) {
      for (std::uint32_t i = nd.first; i < nd.first + nd.count; ++i) {
        const Tri& tr = tris_[i];
        const Eigen::Vector3d q = closest_on_triangle(p, tr.v0, tr.v0 + tr.e1, tr.v0 + tr.e2);
        const double d2 = (q - p).squaredNorm();
        if (d2 < best2) {
          best2 = d2;
          found = true;
          if (face) *face = tr.face;
          if (point) *point = q;
        }
      }
    } else if (sp + 2 <= kStack) {
      // Nearer child popped first.
      const std::uint32_t l = nd.first, r = nd.first + 1;
      const bool left_near = box_d2(nodes_[l]) <= box_d2(nodes_[r]);
      stack[sp++] = left_near ? r : l;
      stack[sp++] = left_near ? l : r;
    }
  }
  return found ? std::sqrt(best2) : kInfinity;
}

}  // namespace echosight
