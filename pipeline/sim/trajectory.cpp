#include "pipeline/sim/trajectory.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <stdexcept>

#include "pipeline/geometry/angles.h"
#include "pipeline/sim/sim_random.h"

namespace echosight {

namespace {}

Trajectory::Trajectory(const SimTrajectoryConfig& cfg, const Eigen::AlignedBox3d& target,
                       const Eigen::Isometry3d& probe_to_flange)
    : cfg_(cfg), flange_to_probe_(probe_to_flange.inverse()) {
  if (!(cfg.sweep_speed_mps > 0) || !(cfg.transition_speed_mps > 0) ||
      !(cfg.transition_rate_deg_s > 0) || !(cfg.pass_length_scale > 0))
    throw std::invalid_argument("sim.trajectory: speeds and pass_length_scale must be > 0");
  const double yaw = cfg.sweep_yaw_deg * kDeg;
  const Eigen::Vector3d u(std::cos(yaw), std::sin(yaw), 0);   // sweep direction
  const Eigen::Vector3d v(-std::sin(yaw), std::cos(yaw), 0);  // across the sweep
  const Eigen::Vector3d down(0, 0, -1);

  // The target box's extent along u and v about its centre.
  const Eigen::Vector3d c = target.center();
  double eu = 0, ev = 0;
  for (int k = 0; k < 8; ++k) {
    const Eigen::Vector3d corner = target.corner(static_cast<Eigen::AlignedBox3d::CornerType>(k));
    eu = std::max(eu, std::fabs((corner - c).dot(u)));
    ev = std::max(ev, std::fabs((corner - c).dot(v)));
  }
  const double half_len = (eu + cfg.pass_margin_m) * cfg.pass_length_scale;
  const Eigen::Vector3d centre(c.x(), c.y(), cfg.probe_height_m);

  // Level orientation: probe z (central beam) down, probe x (image x, lateral) along v, so the
  // probe y axis (elevation, the image plane's normal) is z cross x = u, the sweep direction.
  Eigen::Matrix3d level;
  level.col(0) = v;
  level.col(1) = down.cross(v);
  level.col(2) = down;
  const Eigen::Quaterniond q_level(level);

  int dir = 1;  // serpentine: every pass starts where the previous one ended
  auto pass = [&](const std::string& name, double lateral, const Eigen::Quaterniond& q) {
    const Eigen::Vector3d mid = centre + lateral * v;
    const Eigen::Vector3d a = mid - dir * half_len * u, b = mid + dir * half_len * u;
    if (segments_.empty()) {
      add_pass(name, a, b, q);
    } else {
      add_transition(a, q);
      add_pass(name, a, b, q);
    }
    dir = -dir;
  };

  q_level_ = q_level;
  if (cfg.kind == SimTrajectoryConfig::Kind::kFreehand) {
    build_freehand(target);
    return;
  }
  if (cfg.kind == SimTrajectoryConfig::Kind::kVertical) {
    if (!(cfg.vertical_duration_s > 0) || !(cfg.vertical_period_s > 0))
      throw std::invalid_argument("sim.trajectory: vertical duration and period must be > 0");
    vertical_ = true;
    Segment s;
    s.kind = Segment::Kind::kPass;
    s.name = "vertical";
    s.duration = cfg.vertical_duration_s;
    s.p0 = s.p1 = centre;
    s.q0 = s.q1 = q_level;
    segments_.push_back(s);
    starts_.push_back(0.0);
    duration_s_ = s.duration;
    return;
  }
  if (cfg.kind == SimTrajectoryConfig::Kind::kCalibration) {
    if (!(cfg.calibration_duration_s > 0) || cfg.calibration_passes < 1)
      throw std::invalid_argument("sim.trajectory: calibration duration must be > 0, passes >= 1");
    calibration_ = true;
    Segment s;
    s.kind = Segment::Kind::kPass;
    s.name = "calibration";
    s.duration = cfg.calibration_duration_s;
    s.p0 = s.p1 = centre;
    s.q0 = s.q1 = q_level;
    segments_.push_back(s);
    starts_.push_back(0.0);
    duration_s_ = s.duration;
    return;
  }
  char name[64];
  const int grid_passes = cfg.kind == SimTrajectoryConfig::Kind::kTiltOnly ? 0 : cfg.grid_passes;
  for (int i = 0; i < grid_passes; ++i) {
    std::snprintf(name, sizeof name, "grid %d/%d", i + 1, grid_passes);
    pass(name, (i - 0.5 * (grid_passes - 1)) * cfg.grid_pass_spacing_m, q_level);
  }
  // Tilted passes: roll by phi about u; the central beam then leans towards +v by phi, so the
  // apex moves to -v by (height above the target's centre) * tan(phi) to keep it on target.
  for (double deg : cfg.tilt_angles_deg) {
    const double phi = deg * kDeg;
    const Eigen::Quaterniond q = Eigen::Quaterniond(Eigen::AngleAxisd(phi, u)) * q_level;
    const double offset = -(cfg.probe_height_m - c.z()) * std::tan(phi);
    for (int i = 0; i < cfg.passes_per_tilt; ++i) {
      std::snprintf(name, sizeof name, "tilt %+g %d/%d", deg, i + 1, cfg.passes_per_tilt);
      pass(name, offset + (i - 0.5 * (cfg.passes_per_tilt - 1)) * cfg.tilt_pass_spacing_m, q);
    }
  }
  if (segments_.empty()) throw std::invalid_argument("sim.trajectory: no passes configured");
  starts_.reserve(segments_.size());
  for (const Segment& s : segments_) starts_.push_back(s.t0);
  duration_s_ = segments_.back().t0 + segments_.back().duration;
}

void Trajectory::add_pass(const std::string& name, const Eigen::Vector3d& a,
                          const Eigen::Vector3d& b, const Eigen::Quaterniond& q) {
  Segment s;
  s.kind = Segment::Kind::kPass;
  s.name = name;
  s.t0 = segments_.empty() ? 0.0 : segments_.back().t0 + segments_.back().duration;
  s.p0 = a;
  s.p1 = b;
  s.q0 = s.q1 = q;
  const double len = (b - a).norm(), v = cfg_.sweep_speed_mps;
  // The ramps cover v * ramp / 2 each; a pass too short for them gets shorter ramps.
  s.ramp_s = std::min(cfg_.ramp_s, len / v);
  s.duration = len / v + s.ramp_s;
  segments_.push_back(s);
}

void Trajectory::add_transition(const Eigen::Vector3d& p1, const Eigen::Quaterniond& q1) {
  const Segment& prev = segments_.back();
  Segment s;
  s.kind = Segment::Kind::kTransition;
  s.name = "transition";
  s.t0 = prev.t0 + prev.duration;
  s.p0 = prev.p1;
  s.q0 = prev.q1;
  s.p1 = p1;
  s.q1 = q1;
  const double dist = (p1 - s.p0).norm();
  const double angle = s.q0.angularDistance(q1) / kDeg;
  s.duration = std::max({cfg_.min_transition_s, dist / cfg_.transition_speed_mps,
                         angle / cfg_.transition_rate_deg_s});
  segments_.push_back(s);
}

double Trajectory::progress(const Segment& s, double tau) noexcept {
  if (s.duration <= 0) return 1.0;
  tau = std::clamp(tau, 0.0, s.duration);
  if (s.kind == Segment::Kind::kTransition) {
    const double x = tau / s.duration;  // minimum jerk: 10x^3 - 15x^4 + 6x^5
    return x * x * x * (10.0 + x * (-15.0 + 6.0 * x));
  }
  // Pass: speed v * smoothstep(tau / ramp) up, cruise at v, mirrored down. Distance along the
  // ramp-up is v * ramp * (x^3 - x^4 / 2); both ramps together cost ramp_s of extra time.
  const double r = s.ramp_s, cruise = s.duration - r;  // = len / v
  const double len_over_v = cruise;
  auto ramp_dist = [r](double t) {  // in units of v (seconds at cruise speed)
    if (r <= 0) return t;
    const double x = t / r;
    return r * x * x * x * (1.0 - 0.5 * x);
  };
  double d;
  if (tau < r) {
    d = ramp_dist(tau);
  } else if (tau <= s.duration - r) {
    d = 0.5 * r + (tau - r);
  } else {
    d = len_over_v - ramp_dist(s.duration - tau);
  }
  return len_over_v > 0 ? std::clamp(d / len_over_v, 0.0, 1.0) : 1.0;
}

void Trajectory::build_freehand(const Eigen::AlignedBox3d& target) {
  const SimTrajectoryConfig& c = cfg_;
  if (!(c.freehand_duration_s > 0) || !(c.freehand_speed_mps > 0))
    throw std::invalid_argument("sim.trajectory: freehand duration and speed must be > 0");
  freehand_ = true;
  const Eigen::Vector3d centre = target.center();
  const Eigen::Vector3d half = 0.5 * target.sizes();
  wander_centre_ = Eigen::Vector3d(centre.x(), centre.y(), c.probe_height_m);
  wander_half_ = Eigen::Vector3d(half.x() + c.freehand_margin_m, half.y() + c.freehand_margin_m,
                                 c.freehand_height_range_m);
  wander_angle_ =
      Eigen::Vector3d(c.freehand_tilt_deg, c.freehand_tilt_deg, c.freehand_yaw_deg) * kDeg;
  // Three octave-like sines per degree of freedom: weights 1, 1/2, 1/4 (normalised so the sum
  // stays within [-1, 1]); angular frequencies about 1, 2.3 and 4.6 (times a seeded 0.7..1.3,
  // so the six degrees of freedom never lock into one period); seeded phases.
  constexpr std::uint64_t kStream = 0x66726565;  // "free"
  const double weights[3] = {4.0 / 7.0, 2.0 / 7.0, 1.0 / 7.0};
  const double octave[3] = {1.0, 2.3, 4.6};
  for (int d = 0; d < 6; ++d)
    for (int i = 0; i < 3; ++i) {
      Sine& s = sines_[d][i];
      s.weight = weights[i];
      s.omega = octave[i] * (0.7 + 0.6 * sim_random::uniform(sim_random::hash(
                                             c.freehand_seed, kStream, 2 * (3 * d + i))));
      s.phase = 6.283185307179586 * sim_random::uniform(sim_random::hash(c.freehand_seed, kStream,
                                                                         2 * (3 * d + i) + 1));
    }
  // Scaling every frequency by k scales every velocity by k: measure the mean apex speed at
  // k = 1 over the scan's (scaled) length, then set k. Three rounds, as the window depends on k.
  for (int round = 0; round < 3; ++round) {
    const double span = c.freehand_duration_s * time_scale_;  // unscaled time covered
    const int n = 4000;
    double path = 0;
    Eigen::Vector3d prev(wander(0, 0), wander(1, 0), wander(2, 0));
    for (int k = 1; k <= n; ++k) {
      const double u = span * k / n;
      const Eigen::Vector3d p(wander(0, u), wander(1, u), wander(2, u));
      path += (p - prev).cwiseProduct(wander_half_).norm();
      prev = p;
    }
    const double speed_at_1 = path / span;  // metres per unscaled second
    if (!(speed_at_1 > 0)) throw std::invalid_argument("sim.trajectory: freehand does not move");
    time_scale_ = c.freehand_speed_mps / speed_at_1;
  }
  Segment s;
  s.kind = Segment::Kind::kPass;
  s.name = "freehand";
  s.t0 = 0;
  s.duration = c.freehand_duration_s;
  s.p0 = freehand_probe_to_base(0).translation();
  s.p1 = freehand_probe_to_base(s.duration).translation();
  s.q0 = Eigen::Quaterniond(freehand_probe_to_base(0).linear());
  s.q1 = Eigen::Quaterniond(freehand_probe_to_base(s.duration).linear());
  segments_.push_back(s);
  starts_.push_back(0.0);
  duration_s_ = s.duration;
}

double Trajectory::wander(int dof, double u) const noexcept {
  double v = 0;
  for (const Sine& s : sines_[dof]) v += s.weight * std::sin(s.omega * u + s.phase);
  return v;
}

Eigen::Isometry3d Trajectory::freehand_probe_to_base(double t_s) const noexcept {
  const double u = t_s * time_scale_;
  Eigen::Isometry3d out = Eigen::Isometry3d::Identity();
  out.translation() =
      wander_centre_ +
      Eigen::Vector3d(wander(0, u), wander(1, u), wander(2, u)).cwiseProduct(wander_half_);
  const double roll = wander_angle_.x() * wander(3, u), pitch = wander_angle_.y() * wander(4, u),
               yaw = wander_angle_.z() * wander(5, u);
  // Yaw about the vertical, then the beam tipped by pitch (about base y) and roll (about base x).
  out.linear() = (Eigen::AngleAxisd(roll, Eigen::Vector3d::UnitX()) *
                  Eigen::AngleAxisd(pitch, Eigen::Vector3d::UnitY()) *
                  Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()) * q_level_)
                     .toRotationMatrix();
  return out;
}

Eigen::Isometry3d Trajectory::calibration_probe_to_base(double t_s) const noexcept {
  const SimTrajectoryConfig& c = cfg_;
  constexpr double kTwoPi = 6.283185307179586;
  const double d = c.calibration_duration_s;
  const double yaw = c.sweep_yaw_deg * kDeg + 0.5 * kTwoPi * t_s / d;
  const Eigen::Vector3d u(std::cos(yaw), std::sin(yaw), 0);   // sweep direction (probe y)
  const Eigen::Vector3d v(-std::sin(yaw), std::cos(yaw), 0);  // across it (probe x)
  const Eigen::Vector3d down(0, 0, -1);
  Eigen::Matrix3d level;
  level.col(0) = v;
  level.col(1) = down.cross(v);
  level.col(2) = down;
  const double a = c.calibration_tilt_deg * kDeg;
  const double roll = a * std::sin(kTwoPi * t_s / 7.3);         // in the image plane
  const double pitch = a * std::sin(kTwoPi * t_s / 5.1 + 1.0);  // out of it
  Eigen::Isometry3d out = Eigen::Isometry3d::Identity();
  out.linear() =
      (Eigen::AngleAxisd(roll, u) * Eigen::AngleAxisd(pitch, v)).toRotationMatrix() * level;
  const Segment& s = segments_.front();
  out.translation() =
      s.p0 + c.calibration_pass_half_m * std::sin(kTwoPi * t_s * c.calibration_passes / d) * u +
      Eigen::Vector3d(0, 0, c.calibration_height_range_m * std::sin(kTwoPi * t_s / 4.3 + 2.0));
  return out;
}

Eigen::Isometry3d Trajectory::probe_to_base(double t_s) const noexcept {
  t_s = std::clamp(t_s, 0.0, duration_s_);
  if (freehand_) return freehand_probe_to_base(t_s);
  if (calibration_) return calibration_probe_to_base(t_s);
  if (vertical_) {
    // Starts at rest at the top: z = h + A cos(2 pi t / T).
    const Segment& s = segments_.front();
    Eigen::Isometry3d out = Eigen::Isometry3d::Identity();
    out.linear() = s.q0.toRotationMatrix();
    out.translation() = s.p0;
    out.translation().z() +=
        cfg_.vertical_amplitude_m * std::cos(6.283185307179586 * t_s / cfg_.vertical_period_s);
    return out;
  }
  auto it = std::upper_bound(starts_.begin(), starts_.end(), t_s);
  const std::size_t i =
      it == starts_.begin() ? 0 : static_cast<std::size_t>(it - starts_.begin() - 1);
  const Segment& s = segments_[i];
  const double a = progress(s, t_s - s.t0);
  Eigen::Isometry3d out = Eigen::Isometry3d::Identity();
  out.linear() = s.q0.slerp(a, s.q1).toRotationMatrix();
  out.translation() = s.p0 + a * (s.p1 - s.p0);
  return out;
}

Eigen::Isometry3d Trajectory::flange_to_base(double t_s) const noexcept {
  // FlangeToBase = ProbeToBase * FlangeToProbe.
  return probe_to_base(t_s) * flange_to_probe_;
}

}  // namespace echosight
