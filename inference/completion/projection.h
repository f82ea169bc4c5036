#pragma once
// Points and meshes into XYZ views (multi_view.h) with an explicit z-buffer: each pixel keeps the
// point nearest to its camera (smallest depth along the view axis; on equal depth the first one).
//
// project_points: every point lands in the one pixel containing it (`splat` > 0 also fills the
// (2 splat + 1)^2 pixels around it, each still z-buffered) - the salt-and-pepper input views of
// a sparse cloud. project_mesh: each pixel's ray is cut with the triangles (Moller-Trumbore), so
// the ground-truth views hold exact surface points, one per pixel the object covers.
// Points or hits outside the cube |x|,|y|,|z| <= 1 cannot be encoded and are dropped (counted).
// Contract: project_points / project_mesh allocate the views and the z-buffer (dataset and
// evaluation side); project_points_into fills the caller's (the worker's start-up sized
// buffers) without allocating. No exceptions.
#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <vector>

#include "inference/completion/multi_view.h"

namespace echosight::completion {

struct ProjectionStats {
  std::size_t written = 0;  // pixel writes that won the z-buffer
  std::size_t dropped = 0;  // points / hits outside the encodable cube
};

MultiView project_points(const ViewRig& rig, const std::vector<Eigen::Vector3f>& points,
                         int splat = 0, ProjectionStats* stats = nullptr);

// project_points into *views (sized to the rig: every value overwritten) with depth, a
// views->pixel_count() scratch z-buffer.
void project_points_into(const ViewRig& rig, const Eigen::Vector3f* points, std::size_t n,
                         int splat, MultiView* views, float* depth,
                         ProjectionStats* stats = nullptr) noexcept;

MultiView project_mesh(const ViewRig& rig, const std::vector<Eigen::Vector3f>& vertices,
                       const std::vector<std::array<std::uint32_t, 3>>& faces,
                       ProjectionStats* stats = nullptr);

}  // namespace echosight::completion
