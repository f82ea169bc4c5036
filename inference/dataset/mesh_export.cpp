#include "inference/dataset/mesh_export.h"

#include <cstdint>
#include <cstring>
#include <fstream>

namespace echosight::seg {

std::string write_labelled_ply(const LabelledMesh& mesh, const std::string& path) {
  if (const std::string e = check_mesh(mesh); !e.empty()) return path + ": " + e;
  std::ofstream f(path, std::ios::binary);
  if (!f) return path + ": cannot open for writing";
  f << "ply\nformat binary_little_endian 1.0\n"
    << "comment echosight dataset object: metres, object frame; label = part "
       "(docs/file-formats.md)\n"
    << "element vertex " << mesh.vertices.size()
    << "\nproperty float x\nproperty float y\nproperty float z\n"
    << "element face " << mesh.faces.size()
    << "\nproperty list uchar int vertex_indices\nproperty uchar label\nend_header\n";
  for (const Eigen::Vector3f& v : mesh.vertices) {
    const float xyz[3] = {v.x(), v.y(), v.z()};
    f.write(reinterpret_cast<const char*>(xyz), sizeof xyz);  // x86-64: little endian
  }
  for (std::size_t i = 0; i < mesh.faces.size(); ++i) {
    char rec[1 + 12 + 1];
    rec[0] = 3;
    for (int k = 0; k < 3; ++k) {
      const std::int32_t idx =
          static_cast<std::int32_t>(mesh.faces[i][static_cast<std::size_t>(k)]);
      std::memcpy(rec + 1 + 4 * k, &idx, 4);
    }
    rec[13] = static_cast<char>(mesh.face_labels[i]);
    f.write(rec, sizeof rec);
  }
  f.close();
  if (!f) return path + ": write failed";
  return "";
}

}  // namespace echosight::seg
