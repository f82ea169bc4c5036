#pragma once
// Writes a LabelledMesh as a binary little-endian PLY (float x y z per vertex; per face a uchar
// vertex count, int indices and a uchar `label`), the form the simulator's scene loader
// (pipeline/sim/mesh_io.h, config `sim.scene.mesh_N.path`) and other tools (MeshLab, Open3D)
// read. Used to scan the dataset's procedural objects through the simulator
// (docs/segmentation.md, "Training clouds from the scan path").
#include <string>

#include "inference/dataset/labelled_mesh.h"

namespace echosight::seg {

// Empty on success; else the path and what failed.
std::string write_labelled_ply(const LabelledMesh& mesh, const std::string& path);

}  // namespace echosight::seg
