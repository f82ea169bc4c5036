#pragma once
// Part-labelled mesh files (STL / OBJ / PLY) for the dataset, read by the simulator's loaders
// (pipeline/sim/mesh_io.h: one reader for the whole project) and turned into a LabelledMesh.
// The simulator's part labels are ours except funnel (8), which is superstructure here.
#include <string>

#include "inference/dataset/labelled_mesh.h"

namespace echosight::seg {

struct MeshFileLoad {
  LabelledMesh mesh;
  std::string error;  // empty on success; else mesh_io's located message ("path:LINE: ...")
};

// The largest object a dataset scene holds, in metres (its bed is sampled every 4 mm).
inline constexpr float kMaxDatasetObjectM = 5.0f;

// Faces whose group / material / solid name names no part get 'none'. A mesh larger than
// kMaxDatasetObjectM is an error that says so (usually a file in millimetres).
MeshFileLoad load_labelled_mesh_file(const std::string& path);

}  // namespace echosight::seg
