#pragma once
// The calibration chain, every transform named AToB (maps points of A into B):
//   image pixels --ImageToProbe--> probe (metres) --ProbeToFlange--> flange --FlangeToBase--> base
// ImageToProbe holds the pixel spacing, so it is affine (PLUS writes it the same way, in mm).
// ProbeToFlange is the hand-eye calibration. FlangeToBase is the pose the pose source reports
// ("tracked frame"; for a PLUS recording it is ProbeToReference and ProbeToFlange is identity).
//
// Probe frame convention (when ImageToProbe is derived from the fan rather than given):
// origin at the fan apex (convex) or the middle of the transducer face (linear); +x lateral
// (image +x), +z along the central beam (image +y, away from the probe), +y = z cross x, the
// elevation direction (out of the image plane).
#include <Eigen/Geometry>

#include "pipeline/geometry/fan_geometry.h"

namespace echosight {

inline Eigen::Affine3d image_to_probe_from_fan(const FanGeometry& fan, double mm_per_px_x,
                                               double mm_per_px_y) {
  const double sx = mm_per_px_x * 1e-3, sy = mm_per_px_y * 1e-3;
  Eigen::Matrix3d m;
  // columns: where image x, y, z go (image z = x cross y maps to probe -y, keeping it right-handed)
  m << sx, 0.0, 0.0,   //
      0.0, 0.0, -1.0,  //
      0.0, sy, 0.0;
  double ox = fan.origin_x_px;
  if (fan.kind == FanGeometry::Kind::kLinear)
    ox = 0.5 * (fan.linear_x_start_px + fan.linear_x_stop_px);
  Eigen::Affine3d t = Eigen::Affine3d::Identity();
  t.linear() = m;
  t.translation() = -(m * Eigen::Vector3d(ox, fan.origin_y_px, 0.0));
  return t;
}

}  // namespace echosight
