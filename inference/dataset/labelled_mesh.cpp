#include "inference/dataset/labelled_mesh.h"

#include "inference/seg_classes.h"

namespace echosight::seg {

std::string check_mesh(const LabelledMesh& mesh) {
  if (mesh.face_labels.size() != mesh.faces.size())
    return "mesh has " + std::to_string(mesh.faces.size()) + " faces but " +
           std::to_string(mesh.face_labels.size()) + " face labels";
  for (std::size_t f = 0; f < mesh.faces.size(); ++f) {
    for (std::uint32_t v : mesh.faces[f])
      if (v >= mesh.vertices.size())
        return "face " + std::to_string(f) + " uses vertex " + std::to_string(v) + " of " +
               std::to_string(mesh.vertices.size());
    if (mesh.face_labels[f] >= kSegClassCount)
      return "face " + std::to_string(f) + " has label " + std::to_string(mesh.face_labels[f]) +
             " (classes are 0.." + std::to_string(kSegClassCount - 1) + ")";
  }
  return {};
}

LabelledCloud face_centroids(const LabelledMesh& mesh) {
  LabelledCloud c;
  c.points.reserve(mesh.faces.size());
  c.labels.reserve(mesh.faces.size());
  for (std::size_t f = 0; f < mesh.faces.size(); ++f) {
    const auto& t = mesh.faces[f];
    c.push((mesh.vertices[t[0]] + mesh.vertices[t[1]] + mesh.vertices[t[2]]) / 3.0f,
           mesh.face_labels[f]);
  }
  return c;
}

}  // namespace echosight::seg
