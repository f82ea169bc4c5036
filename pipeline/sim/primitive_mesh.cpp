#include "pipeline/sim/primitive_mesh.h"

#include <algorithm>
#include <cmath>
#include <vector>

#include "pipeline/geometry/angles.h"

namespace echosight {

namespace {

// Largest angular step whose chord stays within err of a circle of radius r.
double angle_step(double r, double err) {
  if (r <= err) return kPi / 2;
  return 2.0 * std::acos(1.0 - err / r);
}

// Adds triangle (a, b, c) wound so its geometric normal agrees with the vertex normals; drops
// degenerate ones (the pole rings of a surface of revolution).
void add_tri(TriangleMesh* m, std::uint32_t a, std::uint32_t b, std::uint32_t c,
             std::uint8_t label) {
  const Eigen::Vector3d& pa = m->vertices[a];
  const Eigen::Vector3d n = (m->vertices[b] - pa).cross(m->vertices[c] - pa);
  if (n.norm() < 1e-18) return;
  const Eigen::Vector3d avg = m->vertex_normals[a] + m->vertex_normals[b] + m->vertex_normals[c];
  if (n.dot(avg) < 0) std::swap(b, c);
  m->faces.push_back({a, b, c});
  m->labels.push_back(label);
}

TriangleMesh revolve(const Eigen::Vector3d& a, double ra, const Eigen::Vector3d& b, double rb,
                     std::uint8_t label, double err) {
  TriangleMesh m;
  const Eigen::Vector3d axis = b - a;
  const double len = axis.norm();
  const Eigen::Vector3d w = axis / len;
  const Eigen::Vector3d u = w.unitOrthogonal(), v = w.cross(u);
  const double theta_t = std::acos(std::clamp((ra - rb) / len, -1.0, 1.0));
  const double step_a = angle_step(ra, err), step_b = angle_step(rb, err);
  const int around = std::max(8, static_cast<int>(std::ceil(2 * kPi / std::min(step_a, step_b))));
  // Profile: (centre, radius, polar angle) from the pole of b to the pole of a.
  struct P {
    const Eigen::Vector3d* c;
    double r, theta;
  };
  std::vector<P> prof;
  const int nb = std::max(2, static_cast<int>(std::ceil(theta_t / step_b)));
  for (int i = 0; i <= nb; ++i) prof.push_back({&b, rb, theta_t * i / nb});
  const int na = std::max(2, static_cast<int>(std::ceil((kPi - theta_t) / step_a)));
  for (int i = 0; i <= na; ++i) prof.push_back({&a, ra, theta_t + (kPi - theta_t) * i / na});
  for (const P& p : prof)
    for (int k = 0; k < around; ++k) {
      const double phi = 2 * kPi * k / around;
      const Eigen::Vector3d n =
          std::cos(p.theta) * w + std::sin(p.theta) * (std::cos(phi) * u + std::sin(phi) * v);
      m.vertices.push_back(*p.c + p.r * n);
      m.vertex_normals.push_back(n);
    }
  for (std::size_t i = 0; i + 1 < prof.size(); ++i)
    for (int k = 0; k < around; ++k) {
      const auto r0 = static_cast<std::uint32_t>(i * around), r1 = r0 + around;
      const auto k0 = static_cast<std::uint32_t>(k),
                 k1 = static_cast<std::uint32_t>((k + 1) % around);
      add_tri(&m, r0 + k0, r1 + k0, r1 + k1, label);
      add_tri(&m, r0 + k0, r1 + k1, r0 + k1, label);
    }
  return m;
}

// Grid coordinates along one box axis: -(h + r) .. h + r, fine over the rounding.
std::vector<double> axis_samples(double h, double r, double err, double flat_step) {
  std::vector<double> s;
  const int m = std::max(1, static_cast<int>(std::ceil((kPi / 4) / angle_step(r, err))));
  const int nf = std::max(1, static_cast<int>(std::ceil(2 * h / flat_step)));
  for (int j = m; j >= 1; --j) s.push_back(-(h + r * std::tan(kPi / 4 * j / m)));
  for (int i = 0; i <= nf; ++i) s.push_back(-h + 2 * h * i / nf);
  for (int j = 1; j <= m; ++j) s.push_back(h + r * std::tan(kPi / 4 * j / m));
  if (h == 0) s.erase(std::unique(s.begin(), s.end()), s.end());
  return s;
}

TriangleMesh round_box(const SdfPrimitive& p, double err, double flat_step) {
  TriangleMesh m;
  const Eigen::Matrix3d to_base = p.to_local.transpose();
  const double r = p.ra;
  std::vector<double> ax[3];
  for (int k = 0; k < 3; ++k) ax[k] = axis_samples(p.half[k], r, err, flat_step);
  for (int k = 0; k < 3; ++k)
    for (int sign : {-1, 1}) {
      const int i1 = (k + 1) % 3, i2 = (k + 2) % 3;
      const auto base = static_cast<std::uint32_t>(m.vertices.size());
      const std::size_t n1 = ax[i1].size(), n2 = ax[i2].size();
      for (std::size_t a = 0; a < n1; ++a)
        for (std::size_t b = 0; b < n2; ++b) {
          Eigen::Vector3d q;
          q[k] = sign * (p.half[k] + r);
          q[i1] = ax[i1][a];
          q[i2] = ax[i2][b];
          const Eigen::Vector3d c = q.cwiseMax(-p.half).cwiseMin(p.half);
          const Eigen::Vector3d n = (q - c).normalized();
          m.vertices.push_back(p.a + to_base * (c + r * n));
          m.vertex_normals.push_back(to_base * n);
        }
      for (std::size_t a = 0; a + 1 < n1; ++a)
        for (std::size_t b = 0; b + 1 < n2; ++b) {
          const auto v00 = static_cast<std::uint32_t>(base + a * n2 + b);
          const auto v01 = v00 + 1, v10 = static_cast<std::uint32_t>(v00 + n2), v11 = v10 + 1;
          add_tri(&m, v00, v10, v11, p.label);
          add_tri(&m, v00, v11, v01, p.label);
        }
    }
  return m;
}
}  // namespace

TriangleMesh tessellate_primitive(const SdfPrimitive& p, double max_error_m, double flat_step_m) {
  switch (p.kind) {
    case SdfPrimitive::Kind::kCapsule:
      return revolve(p.a, p.ra, p.b, p.ra, p.label, max_error_m);
    case SdfPrimitive::Kind::kRoundCone:
      return revolve(p.a, p.ra, p.b, p.rb, p.label, max_error_m);
    case SdfPrimitive::Kind::kRoundBox:
      return round_box(p, max_error_m, flat_step_m);
  }
  return {};
}

}  // namespace echosight
