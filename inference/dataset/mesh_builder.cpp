#include "inference/dataset/mesh_builder.h"

#include <algorithm>
#include <cmath>
#include <numbers>

namespace echosight::seg {

int cells_for(float len, float edge) {
  return std::max(1, static_cast<int>(std::ceil(len / std::max(edge, 1e-6f))));
}

void MeshBuilder::add_patch(const std::function<Eigen::Vector3f(float, float)>& surface, int nu,
                            int nv, std::uint8_t label, const Eigen::Affine3f& to_object) {
  const auto base = static_cast<std::uint32_t>(mesh_.vertices.size());
  for (int j = 0; j <= nv; ++j)
    for (int i = 0; i <= nu; ++i)
      mesh_.vertices.push_back(to_object * surface(static_cast<float>(i) / static_cast<float>(nu),
                                                   static_cast<float>(j) / static_cast<float>(nv)));
  const auto at = [&](int i, int j) { return base + static_cast<std::uint32_t>(j * (nu + 1) + i); };
  for (int j = 0; j < nv; ++j)
    for (int i = 0; i < nu; ++i) {
      mesh_.faces.push_back({at(i, j), at(i + 1, j), at(i + 1, j + 1)});
      mesh_.faces.push_back({at(i, j), at(i + 1, j + 1), at(i, j + 1)});
      mesh_.face_labels.push_back(label);
      mesh_.face_labels.push_back(label);
    }
}

void MeshBuilder::add_hexahedron(const std::array<Eigen::Vector3f, 8>& c, float edge,
                                 std::uint8_t label, const Eigen::Affine3f& to_object) {
  // Each face: four corner indices in patch order (u along a->b, v along a->d).
  static constexpr int kFaces[6][4] = {{0, 1, 3, 2}, {4, 6, 7, 5}, {0, 4, 5, 1},
                                       {2, 3, 7, 6}, {0, 2, 6, 4}, {1, 5, 7, 3}};
  for (const auto& f : kFaces) {
    const Eigen::Vector3f a = c[f[0]], b = c[f[1]], cc = c[f[2]], d = c[f[3]];
    const int nu = cells_for(std::max((b - a).norm(), (cc - d).norm()), edge);
    const int nv = cells_for(std::max((d - a).norm(), (cc - b).norm()), edge);
    add_patch(
        [&](float u, float v) {
          return ((1 - u) * (1 - v)) * a + (u * (1 - v)) * b + (u * v) * cc + ((1 - u) * v) * d;
        },
        nu, nv, label, to_object);
  }
}

void MeshBuilder::add_spindle(float length, float radius, float sharpness, float edge,
                              std::uint8_t label, const Eigen::Affine3f& to_object) {
  const float pi = 3.14159265358979f;
  const int nu = cells_for(length, edge);
  const int nv = std::max(6, cells_for(2 * pi * radius, edge));
  add_patch(
      [&](float u, float v) {
        const float s = 2 * u - 1;
        const float r = radius * std::sqrt(std::max(0.0f, 1 - std::pow(std::fabs(s), sharpness)));
        const float a = 2 * pi * v;
        return Eigen::Vector3f(0.5f * length * s, r * std::cos(a), r * std::sin(a));
      },
      nu, nv, label, to_object);
}

void MeshBuilder::add_box(const Eigen::Vector3f& centre, const Eigen::Vector3f& half, float edge,
                          std::uint8_t label, const Eigen::Affine3f& to_object) {
  std::array<Eigen::Vector3f, 8> c;
  for (int k = 0; k < 8; ++k)
    c[static_cast<std::size_t>(k)] =
        centre + Eigen::Vector3f((k & 1) ? half.x() : -half.x(), (k & 2) ? half.y() : -half.y(),
                                 (k & 4) ? half.z() : -half.z());
  add_hexahedron(c, edge, label, to_object);
}

std::array<Eigen::Vector3f, 8> slab_corners(float x_le, float y0, float z0, float root_chord,
                                            float tip_chord, float span, float sweep,
                                            float dihedral, float thickness_ratio, float side) {
  std::array<Eigen::Vector3f, 8> c;
  for (int k = 0; k < 8; ++k) {
    const bool tip = (k & 2) != 0, trailing = (k & 1) == 0, top = (k & 4) != 0;
    const float chord = tip ? tip_chord : root_chord;
    const float x = x_le - (tip ? sweep : 0.0f) - (trailing ? chord : 0.0f);
    const float y = y0 + side * (tip ? span : 0.0f);
    const float z = z0 + (tip ? span * std::tan(dihedral) : 0.0f) +
                    (top ? 0.5f : -0.5f) * thickness_ratio * chord;
    c[static_cast<std::size_t>(k)] = Eigen::Vector3f(x, y, z);
  }
  return c;
}

std::array<Eigen::Vector3f, 8> fin_corners(float x_le, float z0, float root_chord, float tip_chord,
                                           float h, float sweep, float thickness) {
  std::array<Eigen::Vector3f, 8> c;
  for (int k = 0; k < 8; ++k) {
    const bool trailing = (k & 1) == 0, left = (k & 2) != 0, tip = (k & 4) != 0;
    const float chord = tip ? tip_chord : root_chord;
    c[static_cast<std::size_t>(k)] =
        Eigen::Vector3f(x_le - (tip ? sweep : 0.0f) - (trailing ? chord : 0.0f),
                        (left ? 0.5f : -0.5f) * thickness, z0 + (tip ? h : 0.0f));
  }
  return c;
}

void add_fouling_lumps(MeshBuilder& b, DatasetRng& rng, int lumps, float L, float edge) {
  // Lumps on faces of the clean object (not on each other), each labelled as its face: the
  // builder only appends, so the first `clean` faces stay the object's.
  const std::size_t clean = b.mesh().faces.size();
  if (clean == 0) return;
  for (int k = 0; k < lumps; ++k) {
    const auto i = static_cast<std::size_t>(rng.unit() * static_cast<double>(clean));
    const LabelledMesh& m = b.mesh();
    const auto f = m.faces[i];
    const Eigen::Vector3f a = m.vertices[f[0]], c1 = m.vertices[f[1]], c2 = m.vertices[f[2]];
    const std::uint8_t label = m.face_labels[i];
    const Eigen::Vector3f centre = (a + c1 + c2) / 3.0f;
    Eigen::Vector3f n = (c1 - a).cross(c2 - a);
    n = n.norm() > 0 ? n.normalized() : Eigen::Vector3f::UnitZ();
    const float len = L * rng.uniform(0.02f, 0.05f);
    const float radius = len * rng.uniform(0.25f, 0.45f);
    const float yaw = rng.uniform(0.0f, 2.0f * std::numbers::pi_v<float>);
    b.add_spindle(len, radius, rng.uniform(2.0f, 4.0f), edge, label,
                  Eigen::Translation3f(centre + 0.3f * radius * n) *
                      Eigen::AngleAxisf(yaw, Eigen::Vector3f::UnitZ()));
  }
}

void rest_on_ground(LabelledMesh& m) {
  float zmin = 1e30f;
  for (const auto& v : m.vertices) zmin = std::min(zmin, v.z());
  for (auto& v : m.vertices) v.z() -= zmin;
}
}  // namespace echosight::seg
