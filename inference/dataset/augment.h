#pragma once
// The seed paper's augmentations of labelled clouds ("Point cloud segmentation using PointNet",
// "Datasets"): Gaussian coordinate noise, slicing by a plane through the centroid (partial
// shapes), scanned from one side (only what a sonar above sees), partly buried in the seabed.
#include "inference/dataset/dataset_rng.h"
#include "inference/dataset/labelled_mesh.h"

namespace echosight::seg {

// Adds N(0, sigma^2) to every coordinate.
void add_gaussian_noise(LabelledCloud& cloud, float sigma, DatasetRng& rng);

// Keeps the points with (p - point_on_plane) . normal >= 0.
LabelledCloud keep_half_space(const LabelledCloud& cloud, const Eigen::Vector3f& point_on_plane,
                              const Eigen::Vector3f& normal);

// A unit vector uniform on the sphere.
Eigen::Vector3f random_direction(DatasetRng& rng);

// Hidden-surface removal for a sonar at `viewpoint` looking at `target`: points binned by
// direction (a square grid of `bin_rad` on the plane normal to the view axis, tangent of the
// angle off-axis, so there is no pole); in each bin only points within `depth_tolerance` metres
// of the nearest one are kept (the first echo along each beam). Points behind the sonar go.
LabelledCloud keep_visible_from(const LabelledCloud& cloud, const Eigen::Vector3f& viewpoint,
                                const Eigen::Vector3f& target, float bin_rad,
                                float depth_tolerance);

// The object sunk `depth` metres into a seabed at z = 0: points below z = depth are removed and
// the rest shifted down by `depth`.
LabelledCloud bury(const LabelledCloud& cloud, float depth);

Eigen::Vector3f centroid(const LabelledCloud& cloud);

}  // namespace echosight::seg
