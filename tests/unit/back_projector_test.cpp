// BackProjector against the calibration chain written out by hand.
#include "pipeline/echo/back_projector.h"

#include <gtest/gtest.h>

#include "pipeline/geometry/calibration.h"
#include "pipeline/sim/sim_config.h"

using namespace echosight;

TEST(BackProjector, CentreBeamEchoLandsWhereTheChainSays) {
  const FanGeometry fan = default_sim_fan();
  const Eigen::Affine3d image_to_probe = image_to_probe_from_fan(fan, 0.22, 0.22);
  Eigen::Isometry3d probe_to_flange = Eigen::Isometry3d::Identity();
  probe_to_flange.translation() = Eigen::Vector3d(0, 0, 0.1);
  Eigen::Isometry3d flange_to_base = Eigen::Isometry3d::Identity();
  flange_to_base.linear() =
      Eigen::AngleAxisd(M_PI, Eigen::Vector3d::UnitX()).toRotationMatrix();  // looking down
  flange_to_base.translation() = Eigen::Vector3d(0.3, 0.2, 0.25);
  // 257 beams: beam 128 is the centre line (angle 0), straight down the image.
  BackProjector bp(fan, 257, image_to_probe, probe_to_flange);
  Echo e;
  e.beam = 128;
  e.range_px = 300;
  PointXYZI out[2];
  ASSERT_EQ(bp.project(&e, 1, flange_to_base, out), 1u);
  // Apex is the probe origin; 300 px * 0.22 mm along probe +z; +0.1 m to the flange; flipped down.
  const Eigen::Vector3d want = flange_to_base * (probe_to_flange * Eigen::Vector3d(0, 0, 0.066));
  EXPECT_NEAR(out[0].x, want.x(), 1e-7);
  EXPECT_NEAR(out[0].y, want.y(), 1e-7);
  EXPECT_NEAR(out[0].z, want.z(), 1e-7);
  EXPECT_NEAR(out[0].z, 0.25 - 0.1 - 0.066, 1e-7);
}

TEST(BackProjector, SideBeamFollowsItsAngleAndBadBeamIndicesAreSkipped) {
  const FanGeometry fan = default_sim_fan();
  const Eigen::Affine3d image_to_probe = image_to_probe_from_fan(fan, 0.22, 0.22);
  BackProjector bp(fan, 257, image_to_probe, Eigen::Isometry3d::Identity());
  Echo e[2];
  e[0].beam = 256;  // the last beam: +48 degrees
  e[0].range_px = 100;
  e[1].beam = 9999;  // not a beam of this geometry: skipped, never read out of bounds
  PointXYZI out[2];
  ASSERT_EQ(bp.project(e, 2, Eigen::Isometry3d::Identity(), out), 1u);
  const double a = 48.0 * M_PI / 180.0;
  EXPECT_NEAR(out[0].x, 0.022 * std::sin(a), 1e-7) << "lateral = probe +x";
  EXPECT_NEAR(out[0].z, 0.022 * std::cos(a), 1e-7) << "depth = probe +z";
  EXPECT_NEAR(out[0].y, 0.0, 1e-9) << "in the image plane";
}
