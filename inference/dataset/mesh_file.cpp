#include "inference/dataset/mesh_file.h"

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
  if (!r.error.empty()) r.error = path + ": " + r.error;
  return r;
}

}  // namespace echosight::seg
