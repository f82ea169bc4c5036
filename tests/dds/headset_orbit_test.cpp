// The interactive window's view controls (pipeline/headset/orbit_camera.h, view_controls.h):
// the orbit camera's arithmetic and the mouse / key bindings, without a display.
#include <gtest/gtest.h>

#include <cmath>

#include "pipeline/headset/headset_render.h"
#include "pipeline/headset/orbit_camera.h"
#include "pipeline/headset/view_controls.h"

using namespace echosight::headset;

namespace headset_orbit_test {

// Looking horizontally along base +y from (0.1, -0.4, 0.2): optical x = base x, y = -base z.
Eigen::Isometry3d side_view() {
  Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
  Eigen::Matrix3d r;
  r.col(0) = Eigen::Vector3d::UnitX();
  r.col(1) = -Eigen::Vector3d::UnitZ();
  r.col(2) = Eigen::Vector3d::UnitY();
  t.linear() = r;
  t.translation() = Eigen::Vector3d(0.1, -0.4, 0.2);
  return t;
}

Camera cam_of(const OrbitCamera& o) {
  Camera c;
  c.camera_to_base = o.camera_to_base();
  return c;  // 640 x 480, 60 degrees
}

Eigen::Vector2d pixel(const OrbitCamera& o, const Eigen::Vector3d& p) {
  double u = 0, v = 0, d = 0;
  EXPECT_TRUE(cam_of(o).project(p, &u, &v, &d));
  return {u, v};
}

TEST(HeadsetOrbit, StartsAtItsHomePoseLookingAtTheTarget) {
  OrbitCamera o;
  o.set_home(side_view(), 0.4);
  EXPECT_TRUE(o.camera_to_base().isApprox(side_view(), 1e-12));
  EXPECT_TRUE(o.target().isApprox(Eigen::Vector3d(0.1, 0.0, 0.2), 1e-12));
  EXPECT_DOUBLE_EQ(o.distance(), 0.4);
}

TEST(HeadsetOrbit, OrbitKeepsTheTargetCentredAtItsDistance) {
  OrbitCamera o;
  o.set_home(side_view(), 0.4);
  o.orbit(37, -21);
  o.orbit(-80, 55);
  const Eigen::Vector2d c = pixel(o, o.target());
  EXPECT_NEAR(c.x(), 320, 1e-9);
  EXPECT_NEAR(c.y(), 240, 1e-9);
  EXPECT_NEAR((o.camera_to_base().translation() - o.target()).norm(), 0.4, 1e-12);
  EXPECT_TRUE(o.camera_to_base().linear().isUnitary(1e-12));
  // Reset returns home exactly.
  o.reset();
  EXPECT_TRUE(o.camera_to_base().isApprox(side_view(), 1e-12));
}

TEST(HeadsetOrbit, AFullTurnOfYawComesBackAndTheSceneTurnsWithThePointer) {
  OrbitCamera o;
  o.set_home(side_view(), 0.4);
  const double full_turn_px = 2 * M_PI / OrbitCamera::kRadPerPixel;
  o.orbit(full_turn_px / 2, 0);
  o.orbit(full_turn_px / 2, 0);
  EXPECT_TRUE(o.camera_to_base().isApprox(side_view(), 1e-9));
  // A point on the near side of the target (towards the camera) follows a drag: right moves it
  // right in the image, down moves it down.
  const Eigen::Vector3d near = o.target() + Eigen::Vector3d(0, -0.05, 0);
  const Eigen::Vector2d before = pixel(o, near);
  o.orbit(20, 0);
  EXPECT_GT(pixel(o, near).x(), before.x() + 1);
  o.reset();
  o.orbit(0, 20);
  EXPECT_GT(pixel(o, near).y(), before.y() + 1);
}

TEST(HeadsetOrbit, ZoomChangesOnlyTheDistanceWithinItsLimits) {
  OrbitCamera o;
  o.set_home(side_view(), 0.4);
  const Eigen::Matrix3d r = o.camera_to_base().linear();
  o.zoom(0.5);
  EXPECT_DOUBLE_EQ(o.distance(), 0.2);
  EXPECT_TRUE(o.camera_to_base().linear().isApprox(r, 1e-12));
  EXPECT_TRUE(o.target().isApprox(Eigen::Vector3d(0.1, 0.0, 0.2), 1e-12));
  o.zoom(1e-9);
  EXPECT_DOUBLE_EQ(o.distance(), OrbitCamera::kMinDistance);
  o.zoom(1e12);
  EXPECT_DOUBLE_EQ(o.distance(), OrbitCamera::kMaxDistance);
  o.zoom(0);  // ignored, as is a NaN
  o.zoom(std::nan(""));
  EXPECT_DOUBLE_EQ(o.distance(), OrbitCamera::kMaxDistance);
}

TEST(HeadsetOrbit, PanMovesThePointAtTheTargetsDepthWithThePointer) {
  OrbitCamera o;
  o.set_home(side_view(), 0.4);
  const Eigen::Vector3d old_target = o.target();
  const double f = cam_of(o).focal_px();
  o.pan(30, -12, f);
  const Eigen::Vector2d p = pixel(o, old_target);
  EXPECT_NEAR(p.x(), 320 + 30, 1e-9);
  EXPECT_NEAR(p.y(), 240 - 12, 1e-9);
  EXPECT_NEAR(o.distance(), 0.4, 1e-12);
}

TEST(HeadsetControls, MouseDragsOrbitPanAndZoom) {
  Camera probe;
  ViewControls c(Layers{}, probe.focal_px());
  c.camera().set_home(side_view(), 0.4);
  EXPECT_FALSE(c.touched());
  c.move(10, 10);  // no button held: nothing
  EXPECT_FALSE(c.touched());
  // Left drag: orbit (target fixed, view turned).
  c.press(MouseButton::kLeft, 100, 100, false);
  c.move(140, 100);
  c.release();
  EXPECT_TRUE(c.touched());
  EXPECT_TRUE(c.camera().target().isApprox(Eigen::Vector3d(0.1, 0.0, 0.2), 1e-12));
  EXPECT_FALSE(c.camera().camera_to_base().linear().isApprox(side_view().linear(), 1e-3));
  const Eigen::Isometry3d after_orbit = c.camera().camera_to_base();
  c.move(300, 300);  // released: nothing
  EXPECT_TRUE(c.camera().camera_to_base().isApprox(after_orbit, 1e-12));
  // Shift + left, and middle: pan (target moves, rotation kept).
  c.press(MouseButton::kLeft, 0, 0, true);
  c.move(20, 0);
  c.release();
  const Eigen::Vector3d t1 = c.camera().target();
  EXPECT_GT((t1 - Eigen::Vector3d(0.1, 0.0, 0.2)).norm(), 1e-3);
  EXPECT_TRUE(c.camera().camera_to_base().linear().isApprox(after_orbit.linear(), 1e-12));
  c.press(MouseButton::kMiddle, 0, 0, false);
  c.move(0, 20);
  c.release();
  EXPECT_GT((c.camera().target() - t1).norm(), 1e-3);
  // Right drag down: nearer; wheel away: nearer; key '-': farther.
  const double d0 = c.camera().distance();
  c.press(MouseButton::kRight, 0, 0, false);
  c.move(0, 50);
  c.release();
  EXPECT_NEAR(c.camera().distance(), d0 * std::exp(-50 * ViewControls::kZoomPerPixel), 1e-12);
  const double d1 = c.camera().distance();
  c.wheel(120);
  EXPECT_NEAR(c.camera().distance(), d1 * ViewControls::kZoomPerNotch, 1e-12);
  EXPECT_TRUE(c.key('-'));
  EXPECT_NEAR(c.camera().distance(), d1, 1e-12);
  // r: back home, following the default view again.
  EXPECT_TRUE(c.key('r'));
  EXPECT_FALSE(c.touched());
  EXPECT_TRUE(c.camera().camera_to_base().isApprox(side_view(), 1e-12));
}

TEST(HeadsetControls, KeysToggleLayersAndQuit) {
  ViewControls c(Layers{}, 554.0);
  EXPECT_TRUE(c.take_changed());  // the first frame is drawn
  EXPECT_FALSE(c.take_changed());
  EXPECT_TRUE(c.key(-1));  // waitKey's "no key"
  EXPECT_FALSE(c.take_changed());
  EXPECT_TRUE(c.key('s'));
  EXPECT_FALSE(c.layers()[Layer::kScene]);
  EXPECT_TRUE(c.take_changed());
  EXPECT_TRUE(c.key('1'));  // digits in table order: 1 = scene
  EXPECT_TRUE(c.layers()[Layer::kScene]);
  for (int i = 0; i < kLayerCount; ++i) EXPECT_TRUE(c.key(kLayerInfo[i].key));
  EXPECT_EQ(c.layers().names(), "");
  EXPECT_TRUE(c.key('C'));  // upper case too
  EXPECT_EQ(c.layers().names(), "completion");
  EXPECT_TRUE(c.key('x'));  // not bound: nothing
  EXPECT_EQ(c.layers().names(), "completion");
  EXPECT_FALSE(c.quit());
  EXPECT_FALSE(c.key('q'));
  EXPECT_TRUE(c.quit());
  ViewControls esc(Layers{}, 554.0);
  EXPECT_FALSE(esc.key(27));
  // waitKey codes carry modifier bits above the low byte with some backends.
  ViewControls high(Layers{}, 554.0);
  EXPECT_FALSE(high.key(0x100000 | 'q'));
}

}  // namespace headset_orbit_test
