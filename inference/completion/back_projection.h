#pragma once
// XYZ views back to a point cloud (seed paper, "Point cloud completion via multi-view
// projection": "the multiple views are combined to produce the 3D point cloud"): the foreground
// pixels (multi_view.h) of every view, after `erosion` passes of a 3 x 3 mask erosion (a
// network's edge pixels blend surface and background values, i.e. points pulled towards the
// origin-encoding 0), become points with their XYZ read directly (decode_xyz); the views are
// merged and then a statistical outlier removal drops points whose mean distance to their
// `sor_k` nearest neighbours exceeds the cloud's mean of that by `sor_sigma` standard
// deviations (sor_k = 0: off).
// on_ray: a pixel's point is put on that pixel's camera ray at the depth of its decoded XYZ
// (its depth along the camera's forward axis), instead of at the decoded XYZ itself. Why: a
// convolutional network predicts where along its ray a pixel's surface lies well, but the two
// coordinates across the ray only to within a pixel or so, and the F-score's 1 % threshold is
// about one pixel; the ray fixes those two exactly (docs/completion.md measures both).
// threshold: a pixel is foreground when its encoded value is farther than this from 0
// (multi_view.h). Why not always kForegroundThreshold: a network trained on squared errors
// writes about q * value at a pixel it thinks is surface with probability q, so the default
// (0.18) takes pixels the network gives even odds of 1 in 5; about 0.43 (half a typical
// surface value, 0.87) asks for even odds (docs/completion.md measures it).
// view_consistency: a pixel's point must lie where every other view has foreground at (or
// next to) the pixel it projects to - inside the visual hull of the four inpainted silhouettes,
// as in multi-view depth fusion. A point outside is moved along its pixel's ray (with on_ray)
// to the nearest depth inside the unit sphere, searched in steps of a pixel's width, and
// dropped when its ray never enters the hull; without on_ray it is dropped. Why: the network's
// silhouettes come right long before its XYZ values do (docs/completion.md), and a point at a
// wrong depth lands, in the other views, off a thin object's silhouette.
// A point outside the cube |x|, |y|, |z| <= 1 (which a view cannot encode; on_ray can put one
// there at the edge of the field of view) is dropped.
// keep_input: the completer (object_completer.h) adds its input points to the back-projected
// ones before the outlier filter - the network fills in what the sensor missed, the measured
// points stay as measured.
// Contract: the free functions allocate (evaluation and dataset side); a BackProjector is sized
// once for a view shape and then runs without allocating (the completion worker). Both give
// the same points in the same order.
#include <Eigen/Core>
#include <vector>

#include "inference/completion/multi_view.h"
#include "inference/completion/point_grid.h"
#include "inference/completion/view_rig.h"

namespace echosight::completion {

struct BackProjectOptions {
  int erosion = 1;
  int sor_k = 8;
  float sor_sigma = 2.0f;
  float threshold = kForegroundThreshold;
  bool on_ray = true;
  bool view_consistency = true;
  bool keep_input = true;
};

struct BackProjectStats {
  std::size_t foreground = 0;    // pixels before erosion
  std::size_t eroded = 0;        // pixels removed by erosion
  std::size_t outliers = 0;      // points removed by the outlier filter
  std::size_t outside = 0;       // points outside the cube |x|, |y|, |z| <= 1 or behind the camera
  std::size_t moved = 0;         // points moved along their ray into the visual hull
  std::size_t inconsistent = 0;  // points dropped: their ray misses the visual hull
};

// The foreground mask of view v after `passes` erosions: height * width bytes, 1 = keep.
std::vector<std::uint8_t> eroded_mask(const MultiView& views, int v, int passes);

// Statistical outlier removal (see above); returns the kept points.
std::vector<Eigen::Vector3f> remove_statistical_outliers(const std::vector<Eigen::Vector3f>& pts,
                                                         int k, float sigma,
                                                         std::size_t* removed = nullptr);

std::vector<Eigen::Vector3f> back_project(const MultiView& views,
                                          const BackProjectOptions& options = {},
                                          BackProjectStats* stats = nullptr);

class BackProjector {
 public:
  // Every buffer for views x height x width views (all their pixels as points, at most) and
  // max_extra further points; the cameras of ViewRig(height, width).
  BackProjector(int views, int height, int width, const BackProjectOptions& options,
                std::size_t max_extra = 0);
  // The points of `views` (that shape), followed by extra[0, n_extra) (n_extra at most
  // max_extra; more are ignored), through the outlier filter into points(); returns their count.
  // No allocation.
  std::size_t run(const MultiView& views, BackProjectStats* stats = nullptr,
                  const Eigen::Vector3f* extra = nullptr, std::size_t n_extra = 0) noexcept;
  const Eigen::Vector3f* points() const noexcept { return kept_.data(); }
  const BackProjectOptions& options() const noexcept { return options_; }

 private:
  void erode(const MultiView& views, int v) noexcept;
  bool seen_by_the_other_views(const Eigen::Vector3f& p, int v) const noexcept;
  bool move_into_hull(Eigen::Vector3f* p, int v, int col, int row) const noexcept;
  std::size_t filter_outliers(std::size_t n, std::size_t* removed) noexcept;

  BackProjectOptions options_;
  ViewRig rig_;
  std::size_t max_extra_;
  std::vector<std::uint8_t> mask_, next_;
  std::vector<std::uint8_t> silhouettes_;  // every view's foreground, before erosion
  std::vector<Eigen::Vector3f> pts_, kept_;
  std::vector<double> mean_dist_;
  std::vector<float> knn_;
  PointGrid grid_;
};

}  // namespace echosight::completion
