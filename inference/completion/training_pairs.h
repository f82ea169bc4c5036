#pragma once
// Training pairs for the completion network from meshes (seed paper, "Point cloud completion via
// multi-view projection": "the slicing, random vertex shifting, and down-sampling steps ... were
// applied. Using the same transformation matrices, projections of these point clouds were also
// created from the same camera views"). Per object and input size N:
//   1. a random turn about z (the worker does not know the object's heading);
//   2. `dense_points` points uniformly on the surface (area-weighted triangles);
//   3. slicing: the half on one side of a random plane through the centroid of those points
//      (topped up with more samples of that half when fewer than N are left);
//   4. random vertex shifting: N(0, (shift * bounding-box diagonal)^2) on every coordinate;
//   5. down-sampling: N of the remaining points, uniformly at random without replacement
//      (not FPS: sonar points are uneven, and the paper's input views are salt-and-pepper);
//   6. the normalised object frame from the input alone (what the worker will have): centre =
//      the input's bounding-box centre, scale = 2 x its half-diagonal (metres = p * scale +
//      centre, so the input's half-diagonal becomes 0.5);
//   7. ground truth: the turned mesh in the same frame, ray cast into the rig's views
//      (projection.h); the input's views are project_points of the input (cheap, so not stored).
#include <Eigen/Core>
#include <string>
#include <vector>

#include "inference/completion/multi_view.h"
#include "inference/dataset/dataset_rng.h"
#include "inference/dataset/labelled_mesh.h"

namespace echosight::completion {

struct PairOptions {
  std::size_t dense_points = 20000;
  float shift = 0.005f;  // sigma of the vertex shifting, share of the bounding-box diagonal
  bool slice = true;
  bool turn = true;
};

struct TrainingPair {
  std::vector<Eigen::Vector3f> input;  // N points, normalised frame
  Eigen::Vector3f centre{0, 0, 0};     // metres, object frame (after the turn)
  float scale = 1;
  MultiView truth;                // the rig's views of the mesh
  std::size_t truth_dropped = 0;  // mesh hits outside the encodable cube
};

// Empty `error` on success; a mesh with no area or fewer surface points than N is refused.
struct PairResult {
  TrainingPair pair;
  std::string error;
};
PairResult make_training_pair(const seg::LabelledMesh& mesh, std::size_t input_points,
                              const ViewRig& rig, const PairOptions& options, seg::DatasetRng& rng);

// Uniform surface samples (area-weighted triangle choice, uniform barycentric).
std::vector<Eigen::Vector3f> sample_surface(const seg::LabelledMesh& mesh, std::size_t n,
                                            seg::DatasetRng& rng);

}  // namespace echosight::completion
