// Simulator image formation: echoes where the ray geometry puts them, the shadow behind the
// object, reverberation, nothing outside the fan but the overlay, speckle only with noise on,
// determinism by seed. The render time is a benchmark: `sim_render` in bench/echo_bench.cpp.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <memory>
#include <vector>

#include "pipeline/sim/fan_renderer.h"
#include "pipeline/sim/scanner_overlay.h"
#include "pipeline/sim/simulation.h"
#include "tests/unit/sim_centre_ray.h"

using namespace echosight;

namespace {

using test::centre_ray;
using test::CentreRay;

// First frame whose central beam first hits `kind` head-on (for objects: the top of the
// fuselage, at least 6 mm from its edges in the image plane, with the bed behind).
CentreRay find_head_on_frame(const Simulation& sim, SurfaceKind kind) {
  for (std::uint64_t k = 0; k < sim.frame_count(); ++k) {
    CentreRay c = centre_ray(sim, k);
    if (!c.cast.first.hit || c.cast.first.kind != kind) continue;
    if (kind != SurfaceKind::kObject) return c;
    if (c.cast.first.label != kLabelBody || !c.cast.bed_behind.hit) continue;
    // Head-on: the normal within ~8 degrees of the beam, i.e. near the fuselage's crest.
    const double t = seconds_from_ns(sim.frame_time_ns(k));
    const Eigen::Vector3d beam =
        (sim.trajectory().flange_to_base(t) * sim.rig().probe_to_flange).linear().col(2);
    if (-c.cast.first.normal.dot(beam) > 0.99) return c;
  }
  ADD_FAILURE() << "no frame found";
  return {};
}

SimConfig quiet(int elevation_rays) {
  SimConfig c = quick_sim_config();
  c.noise = false;
  c.render.elevation_rays = elevation_rays;
  return c;
}

// Grey values down the image column through the apex, indexed by pixel radius.
std::vector<int> centre_column(const std::vector<std::uint8_t>& img, const FanGeometry& fan) {
  std::vector<int> col(static_cast<std::size_t>(fan.radius_stop_px) + 1, 0);
  const int x = static_cast<int>(fan.origin_x_px);
  for (int r = static_cast<int>(fan.radius_start_px); r <= static_cast<int>(fan.radius_stop_px);
       ++r) {
    const int y = static_cast<int>(fan.origin_y_px) + r;
    if (y >= 0 && y < fan.image_height)
      col[r] = img[static_cast<std::size_t>(y) * fan.image_width + x];
  }
  return col;
}

int argmax(const std::vector<int>& v, int lo, int hi) {
  lo = std::max(lo, 0);
  hi = std::min(hi, static_cast<int>(v.size()) - 1);
  int best = lo;
  for (int i = lo; i <= hi; ++i)
    if (v[i] > v[best]) best = i;
  return best;
}

std::vector<std::uint8_t> render(FanRenderer& r, const Simulation& sim, std::uint64_t k) {
  std::vector<std::uint8_t> img(static_cast<std::size_t>(r.width()) * r.height());
  r.render(seconds_from_ns(sim.frame_time_ns(k)), k, img.data());
  return img;
}

}  // namespace

TEST(SimRenderer, EchoPeaksWhereTheGeometrySaysObjectAndBedAre) {
  for (int elevation_rays : {1, 3}) {
    const auto sim = Simulation::create(quiet(elevation_rays));
    FanRenderer r(sim);
    ASSERT_EQ(r.beams() % 2, 1) << "auto beam count must include the central beam";
    const FanGeometry& fan = sim->rig().fan;
    for (SurfaceKind kind : {SurfaceKind::kObject, SurfaceKind::kBed}) {
      const CentreRay c = find_head_on_frame(*sim, kind);
      const std::vector<int> col = centre_column(render(r, *sim, c.frame), fan);
      const int peak = argmax(col, static_cast<int>(fan.radius_start_px) + 10,
                              static_cast<int>(fan.radius_stop_px));
      EXPECT_LE(std::fabs(peak - c.r_hit_px), 1.0)
          << "elevation rays " << elevation_rays << ", frame " << c.frame << ", expected r "
          << c.r_hit_px << " px, peak at " << peak;
      EXPECT_GE(col[peak], kind == SurfaceKind::kObject ? 230 : 150);
    }
  }
}

TEST(SimRenderer, BedBehindTheObjectIsShadowedAndReverberationFollows) {
  const auto sim = Simulation::create(quiet(1));
  FanRenderer r(sim);
  const FanGeometry& fan = sim->rig().fan;
  const CentreRay obj = find_head_on_frame(*sim, SurfaceKind::kObject);
  const CentreRay bed = find_head_on_frame(*sim, SurfaceKind::kBed);
  const std::vector<int> c_obj = centre_column(render(r, *sim, obj.frame), fan);
  const std::vector<int> c_bed = centre_column(render(r, *sim, bed.frame), fan);
  const int b = static_cast<int>(std::lround(obj.r_bed_px));
  const int shadowed = c_obj[argmax(c_obj, b - 2, b + 2)];
  const int open =
      c_bed[argmax(c_bed, static_cast<int>(bed.r_hit_px) - 2, static_cast<int>(bed.r_hit_px) + 2)];
  std::printf("[ shadow ] bed echo grey: open %d, behind the fuselage %d\n", open, shadowed);
  EXPECT_LT(shadowed, open - 60);
  // Water just before the shadowed bed is darker still, but the bed is still there.
  EXPECT_GT(shadowed, c_obj[b - 12] + 10);
  // First reverberation at twice the depth below the face.
  const double r0 = fan.radius_start_px;
  const int rev = static_cast<int>(std::lround(r0 + 2 * (obj.r_hit_px - r0)));
  ASSERT_LT(rev + 3, fan.radius_stop_px);
  const int rev_peak = argmax(c_obj, rev - 3, rev + 3);
  EXPECT_LE(std::abs(rev_peak - rev), 1);
  EXPECT_GT(c_obj[rev_peak], c_obj[rev - 15] + 60);
  EXPECT_LT(
      c_obj[rev_peak],
      c_obj[argmax(c_obj, static_cast<int>(obj.r_hit_px) - 2, static_cast<int>(obj.r_hit_px) + 2)]);
}

TEST(SimRenderer, NothingOutsideTheFanButTheOverlay) {
  SimConfig cfg = quick_sim_config();
  const auto sim = Simulation::create(cfg);
  FanRenderer r(sim);
  const FanGeometry& fan = sim->rig().fan;
  const std::vector<std::uint8_t> img = render(r, *sim, 100);
  int overlay_px = 0, outside_mismatch = 0, overlay_near_fan = 0;
  for (int y = 0; y < fan.image_height; ++y)
    for (int x = 0; x < fan.image_width; ++x) {
      const std::size_t i = static_cast<std::size_t>(y) * fan.image_width + x;
      const std::uint8_t ov = r.overlay()[i];
      if (ov) {
        ++overlay_px;
        overlay_near_fan += near_fan(fan, x, y, 3.0);
      }
      if (!fan.contains(x, y)) outside_mismatch += img[i] != ov;
    }
  EXPECT_EQ(outside_mismatch, 0);
  EXPECT_EQ(overlay_near_fan, 0);
  EXPECT_GT(overlay_px, 1000);  // text lines, depth scale, logo
  // Without overlays the outside is black.
  cfg.render.overlays = false;
  const auto plain = Simulation::create(cfg);
  FanRenderer rp(plain);
  const std::vector<std::uint8_t> img2 = render(rp, *plain, 100);
  int lit_outside = 0;
  for (int y = 0; y < fan.image_height; ++y)
    for (int x = 0; x < fan.image_width; ++x)
      if (!fan.contains(x, y))
        lit_outside += img2[static_cast<std::size_t>(y) * fan.image_width + x] != 0;
  EXPECT_EQ(lit_outside, 0);
}

TEST(SimRenderer, SpeckleOnlyWithNoise) {
  // mean grey, mean |difference| of horizontal neighbours, largest such difference
  auto water_stats = [](bool noise, double* mean, double* roughness, int* max_step) {
    SimConfig cfg = quick_sim_config();
    cfg.noise = noise;
    const auto sim = Simulation::create(cfg);
    FanRenderer r(sim);
    const CentreRay c = find_head_on_frame(*sim, SurfaceKind::kBed);
    const std::vector<std::uint8_t> img = render(r, *sim, c.frame);
    const FanGeometry& fan = sim->rig().fan;
    // A patch of water: a few mm below the face (past the ring-down) to 5 mm above the bed.
    const int y0 = static_cast<int>(fan.origin_y_px + fan.radius_start_px + 30);
    const int y1 = static_cast<int>(fan.origin_y_px + c.r_hit_px - 40);
    const int x0 = static_cast<int>(fan.origin_x_px) - 20, x1 = x0 + 40;
    double s = 0, rough = 0;
    int n = 0;
    *max_step = 0;
    for (int y = y0; y < y1; ++y)
      for (int x = x0; x < x1; ++x) {
        const int v = img[static_cast<std::size_t>(y) * fan.image_width + x];
        const int right = img[static_cast<std::size_t>(y) * fan.image_width + x + 1];
        *max_step = std::max(*max_step, std::abs(v - right));
        rough += std::abs(v - right);
        s += v;
        ++n;
      }
    *mean = s / n;
    *roughness = rough / n;
  };
  double mean, rough;
  int step;
  water_stats(false, &mean, &rough, &step);
  std::printf("[ water ] noise off: mean %.1f, mean |step| %.2f, max step %d\n", mean, rough, step);
  EXPECT_LE(step, 2);
  EXPECT_LT(rough, 0.5);
  EXPECT_GT(mean, 5.0);  // turbid water is not black
  water_stats(true, &mean, &rough, &step);
  std::printf("[ water ] noise on:  mean %.1f, mean |step| %.2f, max step %d\n", mean, rough, step);
  EXPECT_GT(rough, 8.0);
  EXPECT_LT(mean, 60.0);  // well below the echoes
}

TEST(SimRenderer, DeterministicBySeed) {
  const SimConfig cfg = quick_sim_config();
  SimConfig other = cfg;
  other.seed = cfg.seed + 1;
  const auto a = Simulation::create(cfg), b = Simulation::create(cfg),
             c = Simulation::create(other);
  FanRenderer ra(a), rb(b), rc(c);
  const std::vector<std::uint8_t> a1 = render(ra, *a, 120);
  const std::vector<std::uint8_t> a2 = render(ra, *a, 7);
  const std::vector<std::uint8_t> a3 = render(ra, *a, 120);  // no state carried between frames
  const std::vector<std::uint8_t> b1 = render(rb, *b, 120);
  const std::vector<std::uint8_t> c1 = render(rc, *c, 120);
  EXPECT_EQ(a1, a3);
  EXPECT_EQ(a1, b1);
  EXPECT_NE(a1, a2);
  std::size_t differ = 0;
  for (std::size_t i = 0; i < a1.size(); ++i) differ += a1[i] != c1[i];
  EXPECT_GT(differ, a1.size() / 10);  // a new seed: new speckle (and a new gravel bed)
}
