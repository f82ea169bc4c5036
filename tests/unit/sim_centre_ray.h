#pragma once
// The fan's central beam in a simulated frame, cast exactly as the back-projection chain maps
// the pixels: the simulator tests read the true first hit and the bed behind it from it.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cstdint>

#include "pipeline/sim/scene.h"
#include "pipeline/sim/scene_objects.h"
#include "pipeline/sim/simulation.h"

namespace echosight::test {

// The central beam's ray in frame k, exactly as the back-projection chain maps the pixels.
struct CentreRay {
  std::uint64_t frame = 0;
  Eigen::Vector3d origin, dir;
  double mpp = 0, t0 = 0, t1 = 0;  // metres per pixel of range, range limits (m)
  RayCast cast;
  double r_hit_px = 0, r_bed_px = 0;
};

inline CentreRay centre_ray(const Simulation& sim, std::uint64_t k) {
  const Rig& rig = sim.rig();
  const double t = seconds_from_ns(sim.frame_time_ns(k));
  const Eigen::Affine3d image_to_base =
      sim.trajectory().flange_to_base(t) * rig.probe_to_flange * rig.image_to_probe;
  CentreRay c;
  c.frame = k;
  c.origin = image_to_base * Eigen::Vector3d(rig.fan.origin_x_px, rig.fan.origin_y_px, 0);
  const Eigen::Vector3d dv = image_to_base.linear() * Eigen::Vector3d(0, 1, 0);
  c.mpp = dv.norm();
  c.dir = dv / c.mpp;
  c.t0 = rig.fan.radius_start_px * c.mpp;
  c.t1 = rig.fan.radius_stop_px * c.mpp;
  sim.scene().cast(c.origin, c.dir, c.t0, c.t1, &c.cast);
  c.r_hit_px = c.cast.first.t / c.mpp;
  c.r_bed_px = c.cast.bed_behind.t / c.mpp;
  return c;
}

// First frame whose central beam hits `kind` (object: the given object's `label` head-on, the
// bed behind it).
inline CentreRay find_frame(const Simulation& sim, SurfaceKind kind,
                            std::uint8_t object = kObjectAirplane, int label = kLabelBody) {
  for (std::uint64_t k = 0; k < sim.frame_count(); ++k) {
    CentreRay c = centre_ray(sim, k);
    if (!c.cast.first.hit || c.cast.first.kind != kind) continue;
    if (kind != SurfaceKind::kObject) return c;
    if (c.cast.first.object != object || !c.cast.bed_behind.hit) continue;
    if (label >= 0 && c.cast.first.label != label) continue;
    if (-c.cast.first.normal.dot(c.dir) > 0.99) return c;
  }
  ADD_FAILURE() << "no frame found";
  return {};
}

}  // namespace echosight::test
