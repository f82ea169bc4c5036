#include "bench/fan_frames.h"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <exception>

#include "bench/bench_random.h"
#include "pipeline/apps/source_factory.h"
#include "pipeline/geometry/rigid.h"
#include "pipeline/sim/simulation.h"

namespace echosight::bench {

Config quick_simulated_scan(const Config& config) {
  Config c = config;
  c.frames.source = "sim";
  c.poses.source = "sim";
  const std::uint64_t seed = c.sim.seed;
  c.sim = quick_sim_config();
  c.sim.seed = seed;
  return c;
}

FrameSet simulator_frames(const Config& config, int n, std::string* why) {
  why->clear();
  FrameSet set;
  Config c = quick_simulated_scan(config);
  double sample_fps = 0;
  try {
    // n frames evenly over the whole scan.
    sample_fps = n / Simulation::create(sim_config_for(c))->duration_s();
    c.sim.fps = sample_fps;
    Sources s = make_sources(c);
    set.width = s.frames->width();
    set.height = s.frames->height();
    const std::size_t bytes = static_cast<std::size_t>(set.width) * set.height;
    std::vector<TimeNs> stamps;
    std::vector<std::uint8_t> buf(bytes);
    int retries = 0;
    while (static_cast<int>(set.frames.size()) < n) {
      FrameInfo info;
      const FrameSource::ReadResult r = s.frames->read(buf.data(), &info);
      if (r == FrameSource::ReadResult::kEnd) break;
      if (r == FrameSource::ReadResult::kRetry) {
        if (++retries > 1000) break;
        continue;
      }
      if (r != FrameSource::ReadResult::kFrame) continue;
      set.frames.push_back(buf);
      stamps.push_back(info.t_capture_ns);
    }
    // The pose nearest in time to each frame (the synchronizer interpolates; for timing the
    // kernels any pose of the scan at that moment is as good).
    std::vector<PoseSample> poses;
    for (;;) {
      PoseSample p;
      PoseReject why_pose = PoseReject::kNone;
      const PoseSource::ReadResult r = s.poses->read(&p, &why_pose, nullptr);
      if (r == PoseSource::ReadResult::kEnd) break;
      if (r == PoseSource::ReadResult::kPose) poses.push_back(p);
      if (r == PoseSource::ReadResult::kRetry && ++retries > 100000) break;
    }
    for (const TimeNs t : stamps) {
      Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
      TimeNs best = -1;
      for (const PoseSample& p : poses) {
        const TimeNs d = std::llabs(p.t_sample_ns - t);
        if (best < 0 || d < best) {
          best = d;
          pose = isometry_from(p.position_m, p.orientation_xyzw);
        }
      }
      set.poses.push_back(pose);
    }
    if (set.frames.empty())
      *why = "the simulator delivered no frame";
    else if (poses.empty())
      *why = "the simulator delivered no pose";
    if (!why->empty()) return {};
    set.origin = "simulator (quick_sim_config, seed " + std::to_string(c.sim.seed) +
                 ", sampled at " + std::to_string(sample_fps).substr(0, 4) +
                 " frames/s: " + std::to_string(set.frames.size()) + " frames over the whole scan)";
  } catch (const std::exception& e) {
    *why = e.what();
    return {};
  }
  return set;
}

FrameSet synthetic_frames(const FanGeometry& fan, int n, std::uint64_t seed) {
  FrameSet set;
  set.width = fan.image_width;
  set.height = fan.image_height;
  set.origin = "synthetic fan frames (bench/fan_frames.cpp, seed " + std::to_string(seed) + ")";
  const int w = fan.image_width, h = fan.image_height;
  const std::size_t npx = static_cast<std::size_t>(w) * h;
  // Range (pixels from the apex) and angle of every pixel, once.
  std::vector<float> range(npx), angle(npx);
  std::vector<std::uint8_t> inside(npx);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      const std::size_t i = static_cast<std::size_t>(y) * w + x;
      const double dx = x - fan.origin_x_px, dy = y - fan.origin_y_px;
      range[i] = static_cast<float>(std::hypot(dx, dy));
      angle[i] = static_cast<float>(std::atan2(dx, dy));
      inside[i] = fan.contains(x, y) ? 1 : 0;
    }
  const double r0 = fan.radius_start_px;
  const double span = fan.angle_max_rad - fan.angle_min_rad;
  Rng rng(seed);
  for (int k = 0; k < n; ++k) {
    std::vector<std::uint8_t> img(npx, 0);
    // Bed ~55 mm below the apex at 0.22 mm/px, undulating and moving with the frame; an object
    // 20 mm above it in a band of beams that drifts across the fan.
    const double depth = 250.0 + 15.0 * std::sin(0.3 * k);
    const double obj_centre =
        fan.angle_min_rad + span * (0.3 + 0.4 * (0.5 + 0.5 * std::sin(0.17 * k)));
    for (std::size_t i = 0; i < npx; ++i) {
      if (!inside[i]) {
        // Scanner overlays: text-like blocks in the corners outside the fan.
        const int x = static_cast<int>(i % w), y = static_cast<int>(i / w);
        if ((x < 90 && y > 20 && y < 140 && (x / 6 + y / 9) % 3 == 0) || (x > w - 40 && y % 40 < 2))
          img[i] = 230;
        continue;
      }
      const double r = range[i], a = angle[i];
      const double bumps = 4.0 * std::sin(9.0 * a + 0.21 * k) + 1.5 * std::sin(41.0 * a - 0.5 * k);
      const double bed_r = (depth + bumps) / std::cos(a);
      const bool on_object = std::fabs(a - obj_centre) < 0.12;
      const double echo_r = on_object ? (depth - 90.0) / std::cos(a) : bed_r;
      double v = 18.0 + 10.0 * rng.rayleigh();  // speckle background (turbid water)
      const double d = r - echo_r;
      const double amp = on_object ? 235.0 : 190.0;
      v += amp * std::exp(-0.5 * d * d / 4.0) * (0.8 + 0.2 * rng.uniform());
      if (d > 0) {
        if (on_object)
          v *= 0.4;  // acoustic shadow behind the object
        else
          v += 70.0 * std::exp(-d / 9.0);  // scatter inside the gravel
      }
      // First reverberation: twice the depth from the probe face.
      const double rev = r - (r0 + 2.0 * (echo_r - r0));
      v += 0.4 * amp * std::exp(-0.5 * rev * rev / 6.0);
      img[i] = static_cast<std::uint8_t>(std::clamp(v, 0.0, 255.0));
    }
    set.frames.push_back(std::move(img));
    // A level pass along base x, the flange's z axis (the probe's central beam) pointing down.
    Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
    pose.linear() =
        Eigen::AngleAxisd(3.14159265358979323846, Eigen::Vector3d::UnitX()).toRotationMatrix();
    pose.translation() = Eigen::Vector3d(0.10 + 0.0005 * k, 0.20, 0.225);
    set.poses.push_back(pose);
  }
  return set;
}

}  // namespace echosight::bench
