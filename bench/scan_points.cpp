#include "bench/scan_points.h"

#include <algorithm>
#include <cmath>

#include "bench/bench_random.h"

namespace echosight::bench {
namespace {

constexpr double kTwoPi = 6.283185307179586;

// Gravel bed top: 25 mm mean, a 3 mm undulation on an 80 mm scale, 1.5 mm stone-sized bumps on
// a 10 mm scale, 0.4 mm grit.
double bed_height(double x, double y) {
  return 0.025 + 0.003 * std::sin(kTwoPi * x / 0.08) * std::cos(kTwoPi * y / 0.08 + 0.7) +
         0.0015 * std::sin(kTwoPi * x / 0.010 + 1.3) * std::sin(kTwoPi * y / 0.011) +
         0.0004 * std::sin(kTwoPi * (x + 0.6 * y) / 0.004);
}

// The object's top surface, or -inf where the beam misses it: an ellipsoid fuselage (180 x 26 x
// 22 mm) centred at (0.30, 0.20) and a flat wing (26 x 160 x 4 mm) across it.
double object_height(double x, double y) {
  double top = -1.0;
  const double ex = (x - 0.30) / 0.090, ey = (y - 0.20) / 0.013;
  const double q = 1.0 - ex * ex - ey * ey;
  if (q > 0) top = 0.024 + 0.011 * std::sqrt(q);
  if (std::fabs(x - 0.29) < 0.013 && std::fabs(y - 0.20) < 0.080) top = std::max(top, 0.031);
  return top;
}

}  // namespace

ScanStream scan_point_stream(const ScanStreamParams& p) {
  ScanStream s;
  const int frames = static_cast<int>(std::floor((p.x_stop_m - p.x_start_m) / p.step_m)) + 1;
  s.points.reserve(static_cast<std::size_t>(frames) * p.beams * p.strip_centres_m.size() *
                   p.repeats);
  Rng rng(p.seed);
  for (int rep = 0; rep < p.repeats; ++rep) {
    for (std::size_t pass = 0; pass < p.strip_centres_m.size(); ++pass) {
      const bool forward = (pass + rep) % 2 == 0;  // serpentine, like the robot
      for (int f = 0; f < frames; ++f) {
        const double x = p.x_start_m + (forward ? f : frames - 1 - f) * p.step_m;
        for (int b = 0; b < p.beams; ++b) {
          const double y = p.strip_centres_m[pass] + p.strip_m * ((b + 0.5) / p.beams - 0.5);
          const double bed = bed_height(x, y), obj = object_height(x, y);
          const bool on_object = obj > bed;
          PointXYZI q;
          q.x = static_cast<float>(x + p.noise_xy_m * rng.gaussian());
          q.y = static_cast<float>(y + p.noise_xy_m * rng.gaussian());
          q.z = static_cast<float>((on_object ? obj : bed) + p.noise_z_m * rng.gaussian());
          q.intensity = static_cast<float>((on_object ? 220.0 : 130.0) + 20.0 * rng.gaussian());
          s.points.push_back(q);
        }
      }
    }
  }
  for (int a = 0; a < 3; ++a) {
    s.min[a] = 1e30f;
    s.max[a] = -1e30f;
  }
  for (const PointXYZI& q : s.points) {
    const float v[3] = {q.x, q.y, q.z};
    for (int a = 0; a < 3; ++a) {
      s.min[a] = std::min(s.min[a], v[a]);
      s.max[a] = std::max(s.max[a], v[a]);
    }
  }
  return s;
}

}  // namespace echosight::bench
