#pragma once
// Measures of a part-labelled mesh that the layout tests share: a fingerprint of its vertices and
// labels (the classic generators' meshes are pinned by it), the bounding box of one part, and the
// set of labels present.
#include <Eigen/Core>
#include <cstdint>
#include <set>

#include "inference/dataset/labelled_mesh.h"
#include "inference/seg_classes.h"

namespace echosight::seg::layout_checks {

inline double mesh_fingerprint(const LabelledMesh& m) {
  double s = 0;
  for (std::size_t i = 0; i < m.vertices.size(); ++i)
    s += (m.vertices[i].x() + 7.0 * m.vertices[i].y() + 13.0 * m.vertices[i].z()) *
         static_cast<double>(i % 97 + 1);
  for (std::size_t i = 0; i < m.faces.size(); ++i)
    s += 1e-3 * m.face_labels[i] * static_cast<double>(i % 89 + 1);
  return s;
}

struct Extent {
  Eigen::Vector3f lo{1e9f, 1e9f, 1e9f}, hi{-1e9f, -1e9f, -1e9f};
  std::size_t faces = 0;
};
// The bounding box of the vertices of faces labelled c.
inline Extent part_extent(const LabelledMesh& m, SegClass c) {
  Extent e;
  for (std::size_t f = 0; f < m.faces.size(); ++f) {
    if (m.face_labels[f] != static_cast<std::uint8_t>(c)) continue;
    ++e.faces;
    for (std::uint32_t v : m.faces[f]) {
      e.lo = e.lo.cwiseMin(m.vertices[v]);
      e.hi = e.hi.cwiseMax(m.vertices[v]);
    }
  }
  return e;
}

inline std::set<int> part_labels(const LabelledMesh& m) {
  return {m.face_labels.begin(), m.face_labels.end()};
}

}  // namespace echosight::seg::layout_checks
