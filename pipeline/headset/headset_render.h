#pragma once
// Renders the augmented view from the viewer's (diver's) pose: a pinhole camera whose pose is
// camera_to_base in the optical convention (camera z forward, x right, y down; the ROS
// *_optical_frame convention), width x height pixels, horizontal field of view fov_deg, principal
// point at the image centre, square pixels. Background black. Layers (view_layers.h), each
// skippable:
//   - scene voxels and the frame points newer than the snapshot: 3x3 splats with a z-buffer,
//     coloured by part label (label_palette.h) or by intensity (0..255 on OpenCV's TURBO map);
//   - the segmentation's labelled region, label colours, over the scene voxels it labels;
//   - the object of interest: every detected object's box outlined in white with its class
//     and score, and the points outside all boxes dimmed (x 0.35) so the object stands out;
//   - the completed object: measured points solid in their label colour, points the
//     completion inferred as a translucent hatch of it (label_palette.h inferred_pixel), drawn
//     over what they are in front of and hidden behind what is in front of them;
//   - the legend (legend.h) of the labels drawn;
//   - the probe: its origin as a white ring and its axes (x red, y green, z blue, 2 cm long).
#include <Eigen/Geometry>
#include <opencv2/core.hpp>
#include <string>

#include "pipeline/headset/headset_scene.h"
#include "pipeline/headset/view_layers.h"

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

// kAuto: by label when a scene or segmentation point carries a label other than 0, else by
// intensity. The completed object has no intensity: it is always drawn by label.
enum class ColourBy { kAuto, kIntensity, kLabel };

struct RenderOptions {
  ColourBy colour = ColourBy::kAuto;
  Layers layers;
  std::string footer;  // one line of text at the bottom (the window's key help); "" for none
};

cv::Mat render_view(const HeadsetScene& scene, const Camera& cam, const RenderOptions& opt);

}  // namespace echosight::headset
