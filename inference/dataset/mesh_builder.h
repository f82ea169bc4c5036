#pragma once
// Builds labelled triangle meshes from parametric patches: the procedural airplanes and ships
// (procedural_shapes.h) are unions of such patches, each with one part label.
#include <Eigen/Geometry>
#include <functional>

#include "inference/dataset/dataset_rng.h"
#include "inference/dataset/labelled_mesh.h"

namespace echosight::seg {

class MeshBuilder {
 public:
  // A (nu x nv)-cell grid over the parameter square [0,1]^2, two triangles per cell; `surface`
  // maps (u, v) to a point. `to_object` places the patch.
  void add_patch(const std::function<Eigen::Vector3f(float u, float v)>& surface, int nu, int nv,
                 std::uint8_t label,
                 const Eigen::Affine3f& to_object = Eigen::Affine3f::Identity());

  // A closed hexahedron from its 8 corners (bit 0: x side, bit 1: y side, bit 2: z side), each
  // face a bilinear patch whose cell count follows its size (cells about `edge` metres wide).
  void add_hexahedron(const std::array<Eigen::Vector3f, 8>& c, float edge, std::uint8_t label,
                      const Eigen::Affine3f& to_object = Eigen::Affine3f::Identity());

  // A closed body of revolution along local x: length `length`, radius profile
  // r(s) = radius * (1 - |s|^sharpness)^0.5 for s in [-1, 1] (blunt for large sharpness).
  void add_spindle(float length, float radius, float sharpness, float edge, std::uint8_t label,
                   const Eigen::Affine3f& to_object = Eigen::Affine3f::Identity());

  // An axis-aligned box centred at `centre` with half sizes `half`.
  void add_box(const Eigen::Vector3f& centre, const Eigen::Vector3f& half, float edge,
               std::uint8_t label, const Eigen::Affine3f& to_object = Eigen::Affine3f::Identity());

  LabelledMesh& mesh() noexcept { return mesh_; }
  LabelledMesh take() { return std::move(mesh_); }

 private:
  LabelledMesh mesh_;
};

// Cells for a patch side of length `len` at cell size `edge` (at least 1).
int cells_for(float len, float edge);

// Shifts the mesh so its lowest vertex is at z = 0 (an object resting on the bed).
void rest_on_ground(LabelledMesh& m);

// Years on the sea bed: `lumps` lumps of growth (small spindles, 2-5 % of the object's length L)
// on random faces of what the builder holds so far, each labelled as the face it grows on.
void add_fouling_lumps(MeshBuilder& b, DatasetRng& rng, int lumps, float L, float edge);

// Corners (add_hexahedron's order) of a wing-like slab: root chord at y = y0 (leading edge
// x_le), tip at y0 + side * span, swept back by `sweep`, lifted by `dihedral` (rad), thickness
// proportional to chord.
std::array<Eigen::Vector3f, 8> slab_corners(float x_le, float y0, float z0, float root_chord,
                                            float tip_chord, float span, float sweep,
                                            float dihedral, float thickness_ratio, float side);
// Corners of a vertical fin: root chord on z = z0 at leading edge x_le, height `h`, swept by
// `sweep`.
std::array<Eigen::Vector3f, 8> fin_corners(float x_le, float z0, float root_chord, float tip_chord,
                                           float h, float sweep, float thickness);

}  // namespace echosight::seg
