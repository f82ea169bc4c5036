#pragma once
// Tessellation of the simulator's SDF primitives (sdf_primitive.h) into closed triangle meshes
// with exact per-vertex normals, so the procedural airplane and ship can be ray cast through
// the BVH like any loaded mesh while their SDFs stay the exact ground truth.
//  - capsule, round cone: a surface of revolution: the cap of sphere b for polar angles
//    0 .. theta_t, the cap of sphere a for theta_t .. pi, cos theta_t = (ra - rb) / |b - a|
//    (the tangent cone between them: a cylinder for the capsule);
//  - round box: the outer box's faces gridded, each grid point q mapped to c + r (q - c) / |q - c|
//    with c = q clamped to the inner box, which puts the grid on the flat faces, the rounded
//    edges and the corner spheres; the grid is fine (equal angles) across the rounding and
//    coarse (flat_step_m) on the flat part, which any step represents exactly.
// Angular steps are chosen so the chord error (sagitta) is at most `max_error_m`.
//
// Contract: start-up only (allocates).
#include "pipeline/sim/sdf_primitive.h"
#include "pipeline/sim/triangle_mesh.h"

namespace echosight {

TriangleMesh tessellate_primitive(const SdfPrimitive& p, double max_error_m,
                                  double flat_step_m = 0.004);

}  // namespace echosight
