#pragma once
// Renders the augmented view from the viewer's (diver's) pose: a pinhole camera whose pose is
// camera_to_base in the optical convention (camera z forward, x right, y down; the ROS
// *_optical_frame convention), width x height pixels, horizontal field of view fov_deg, principal
// point at the image centre, square pixels. Points are drawn as 3x3 splats with a z-buffer,
// coloured by label (fixed palette) when they carry one, else by intensity (0..255 on OpenCV's
// TURBO map); background black. The probe is drawn where its pose projects: its origin as a
// white ring and its axes (x red, y green, z blue, 2 cm long).
#include <Eigen/Geometry>
#include <opencv2/core.hpp>
#include <optional>
#include <vector>

#include "pipeline/headset/headset_scene.h"

namespace echosight::headset {

struct Camera {
  Eigen::Isometry3d camera_to_base = Eigen::Isometry3d::Identity();
  int width = 640, height = 480;
  double fov_deg = 60.0;
  double focal_px() const;
  // Pixel of a base-frame point, or false when behind the camera.
  bool project(const Eigen::Vector3d& p_base, double* u, double* v, double* depth) const;
};

// A camera looking straight down (-z of the base frame) at `target` from `height_m` above it,
// image x along base +x: the default when no viewer pose is given.
Camera overhead_camera(const Eigen::Vector3d& target, double height_m, int width, int height,
                       double fov_deg);

enum class ColourBy { kAuto, kIntensity, kLabel };

cv::Mat render_view(const std::vector<ViewPoint>& points,
                    const std::optional<Eigen::Isometry3d>& probe_to_base, const Camera& cam,
                    ColourBy colour);

}  // namespace echosight::headset
