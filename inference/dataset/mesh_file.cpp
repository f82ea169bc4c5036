#include "inference/dataset/mesh_file.h"

#include <Eigen/Geometry>
#include <cstdio>

#include "inference/seg_classes.h"
#include "pipeline/sim/mesh_io.h"
#include "pipeline/sim/scene_objects.h"

namespace echosight::seg {

MeshFileLoad load_labelled_mesh_file(const std::string& path) {
  MeshFileLoad r;
  TriangleMesh m;
  try {
    m = load_mesh(path);
  } catch (const MeshError& e) {
    r.error = e.what();
    return r;
  }
  r.mesh.vertices.reserve(m.vertices.size());
  for (const Eigen::Vector3d& v : m.vertices) r.mesh.vertices.push_back(v.cast<float>());
  r.mesh.faces = m.faces;
  r.mesh.face_labels.reserve(m.labels.size());
  for (std::size_t i = 0; i < m.labels.size(); ++i) {
    const int l = m.labels[i] == kLabelFunnel ? int(SegClass::kSuperstructure) : m.labels[i];
    if (l >= kSegClassCount) {
      r.error = path + ": face " + std::to_string(i) + ": part label " + std::to_string(l) +
                " is not a segmentation class (0..7)";
      return r;
    }
    r.mesh.face_labels.push_back(static_cast<std::uint8_t>(l));
  }
  r.error = check_mesh(r.mesh);
  if (!r.error.empty()) {
    r.error = path + ": " + r.error;
    return r;
  }
  // make_scene lays every object on a bed sampled every 4 mm around its footprint: a file in
  // millimetres (a 20 mm part read as 20 m) would mean 25 million bed points per scene.
  Eigen::AlignedBox3f box;
  for (const Eigen::Vector3f& v : r.mesh.vertices) box.extend(v);
  const float largest = box.sizes().maxCoeff();
  if (!(largest <= kMaxDatasetObjectM)) {
    char what[256];
    std::snprintf(what, sizeof what,
                  ": %.3g m across; the dataset's objects are at most %.0f m (the units are "
                  "metres: scale a file in millimetres by 0.001 first)",
                  static_cast<double>(largest), static_cast<double>(kMaxDatasetObjectM));
    r.error = path + what;
  }
  return r;
}

}  // namespace echosight::seg
