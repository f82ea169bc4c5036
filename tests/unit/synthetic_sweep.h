#pragma once
// A synthetic calibration sweep for the surface calibration's tests, without the renderer: the
// probe (apex) swings over the plane z = 0 tilting about two axes and moving up and down; each
// frame's echoes are where `beams` rays of the fan's image plane meet the plane, mapped to
// image pixels through the true ImageToProbe; the flange poses are reported through the true
// bracket at 125 Hz and the frames are stamped `video_delay_s` late at 30 Hz. Exact (no noise):
// the estimator must find the truth to the solver's precision.
#include <Eigen/Geometry>
#include <cmath>
#include <cstdint>

#include "pipeline/calib/sweep_record.h"

namespace echosight::test {

struct SyntheticSweep {
  SweepRecord record;
  Eigen::Isometry3d true_probe_to_flange = Eigen::Isometry3d::Identity();
  Eigen::Affine3d image_to_probe = Eigen::Affine3d::Identity();
};

inline Eigen::Isometry3d synthetic_probe_to_base(double t) {
  const double kTwoPi = 6.283185307179586;
  const double yaw = 0.5 * kTwoPi * t / 20.0;
  const Eigen::Vector3d u(std::cos(yaw), std::sin(yaw), 0), v(-std::sin(yaw), std::cos(yaw), 0);
  Eigen::Matrix3d level;
  level.col(0) = v;
  level.col(1) = Eigen::Vector3d(0, 0, -1).cross(v);
  level.col(2) = Eigen::Vector3d(0, 0, -1);
  const double a = 15.0 * kTwoPi / 360.0;
  Eigen::Isometry3d p = Eigen::Isometry3d::Identity();
  p.linear() = (Eigen::AngleAxisd(a * std::sin(kTwoPi * t / 7.3), u) *
                Eigen::AngleAxisd(a * std::sin(kTwoPi * t / 5.1 + 1.0), v))
                   .toRotationMatrix() *
               level;
  p.translation() = Eigen::Vector3d(0.3, 0.2, 0.08) + 0.05 * std::sin(kTwoPi * t / 6.7) * u +
                    Eigen::Vector3d(0, 0, 0.01 * std::sin(kTwoPi * t / 4.3 + 2.0));
  return p;
}

// mm_per_px 0.22 (ImageToProbe of a convex fan with its apex at pixel (410, -20)).
inline SyntheticSweep make_synthetic_sweep(const Eigen::Isometry3d& true_probe_to_flange,
                                           double video_delay_s, double duration_s = 20.0,
                                           int beams = 40) {
  SyntheticSweep s;
  s.true_probe_to_flange = true_probe_to_flange;
  const double mm = 0.22e-3;
  Eigen::Matrix3d m;
  m << mm, 0, 0, 0, 0, -1, 0, mm, 0;
  s.image_to_probe.linear() = m;
  s.image_to_probe.translation() = -(m * Eigen::Vector3d(410, -20, 0));
  const Eigen::Affine3d probe_to_image = s.image_to_probe.inverse();
  const Eigen::Isometry3d flange_to_probe = true_probe_to_flange.inverse();
  for (int k = 0; k * (1.0 / 125) <= duration_s + 0.5; ++k) {
    const double t = k / 125.0;
    const Eigen::Isometry3d fb = synthetic_probe_to_base(t) * flange_to_probe;
    const Eigen::Quaterniond q(fb.linear());
    PoseSample p;
    p.t_sample_ns = static_cast<TimeNs>(std::llround(t * 1e9));
    for (int i = 0; i < 3; ++i) p.position_m[i] = fb.translation()[i];
    p.orientation_xyzw[0] = q.x();
    p.orientation_xyzw[1] = q.y();
    p.orientation_xyzw[2] = q.z();
    p.orientation_xyzw[3] = q.w();
    s.record.poses.push_back(p);
  }
  for (int f = 0; f * (1.0 / 30) <= duration_s; ++f) {
    const double t = f / 30.0;
    const Eigen::Isometry3d pb = synthetic_probe_to_base(t);
    RecordedFrame fr;
    fr.t_s = t + video_delay_s;
    for (int b = 0; b < beams; ++b) {
      const double ang = -0.6 + 1.2 * b / (beams - 1);  // within the 96 degree fan
      const Eigen::Vector3d dir_probe(std::sin(ang), 0, std::cos(ang));
      const Eigen::Vector3d o = pb.translation(), d = pb.linear() * dir_probe;
      if (d.z() > -1e-3) continue;
      const double r = -o.z() / d.z();
      if (r < 0.015 || r > 0.115) continue;
      const Eigen::Vector3d px = probe_to_image * (r * dir_probe);
      fr.echo.emplace_back(static_cast<float>(px.x()), static_cast<float>(px.y()));
    }
    s.record.frames.push_back(fr);
  }
  return s;
}

}  // namespace echosight::test
