#pragma once
// XYZ views back to a point cloud (seed paper, "Point cloud completion via multi-view
// projection": "the multiple views are combined to produce the 3D point cloud"): the foreground
// pixels (multi_view.h) of every view, after `erosion` passes of a 3 x 3 mask erosion (a
// network's edge pixels blend surface and background values, i.e. points pulled towards the
// origin-encoding 0), become points with their XYZ read directly (decode_xyz); the views are
// merged and then a statistical outlier removal drops points whose mean distance to their
// `sor_k` nearest neighbours exceeds the cloud's mean of that by `sor_sigma` standard
// deviations (sor_k = 0: off).
// Contract: the free functions allocate (evaluation and dataset side); a BackProjector is sized
// once for a view shape and then runs without allocating (the completion worker). Both give
// the same points in the same order.
#include <Eigen/Core>
#include <vector>

#include "completion/multi_view.h"
#include "completion/point_grid.h"

namespace echosight::completion {

struct BackProjectOptions {
  int erosion = 1;
  int sor_k = 8;
  float sor_sigma = 2.0f;
};

struct BackProjectStats {
  std::size_t foreground = 0;  // pixels before erosion
  std::size_t eroded = 0;      // pixels removed by erosion
  std::size_t outliers = 0;    // points removed by the outlier filter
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
  // Every buffer for views x height x width views (all their pixels as points, at most).
  BackProjector(int views, int height, int width, const BackProjectOptions& options);
  // The points of `views` (that shape) into points(); returns their count. No allocation.
  std::size_t run(const MultiView& views, BackProjectStats* stats = nullptr) noexcept;
  const Eigen::Vector3f* points() const noexcept { return kept_.data(); }
  const BackProjectOptions& options() const noexcept { return options_; }

 private:
  void erode(const MultiView& views, int v) noexcept;
  std::size_t filter_outliers(std::size_t n, std::size_t* removed) noexcept;

  BackProjectOptions options_;
  std::vector<std::uint8_t> mask_, next_;
  std::vector<Eigen::Vector3f> pts_, kept_;
  std::vector<double> mean_dist_;
  std::vector<float> knn_;
  PointGrid grid_;
};

}  // namespace echosight::completion
