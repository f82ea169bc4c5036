// The simulator's water column (issue 22): suspended particles, rising bubbles and fish as echoes
// in front of the surfaces. Off by default and then nothing changes; on, a frame's truth names
// the particle echoes, deterministically by seed; particles turn over from frame to frame; a
// beam whose first echo is a particle still shows the surface behind it; bubbles rise at their
// speed, fish swim at theirs; [sim.water] keys parse and bad values name the key.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <memory>
#include <string>
#include <vector>

#include "pipeline/config/config.h"
#include "pipeline/sim/fan_renderer.h"
#include "pipeline/sim/simulation.h"
#include "pipeline/sim/water_column.h"

using namespace echosight;

namespace {

SimConfig water_with_particles(double per_litre = 4000) {
  SimConfig c = quick_sim_config();
  c.water.particles_per_litre = per_litre;
  return c;
}

// Everything but the echoes themselves off (as sim_effects_test's bare renderer), so A-line
// peaks are the echoes' amplitudes.
SimConfig bare_water() {
  SimConfig c = water_with_particles();
  c.noise = false;
  SimRenderConfig& r = c.render;
  r.volume_scatter = 0;
  r.ringdown_amp = 0;
  r.reverb_count = 0;
  r.multipath_gain = 0;
  r.attenuation_db_per_cm = 0;
  r.water_attenuation_db_per_cm_mhz2 = 0;
  r.tgc_db_per_cm = 0;
  return c;
}

struct WaterFrame {
  std::vector<std::uint8_t> img;
  std::vector<FanRenderer::BeamTruth> truth;
  std::vector<FanRenderer::WaterEcho> water;
};

WaterFrame render_water_frame(FanRenderer& r, const Simulation& sim, std::uint64_t k) {
  WaterFrame f;
  f.img.resize(static_cast<std::size_t>(r.width()) * r.height());
  r.render(seconds_from_ns(sim.frame_time_ns(k)), k, f.img.data());
  f.truth.assign(r.beam_truth(), r.beam_truth() + r.beams());
  f.water.assign(r.water_echoes(), r.water_echoes() + r.water_echo_count());
  return f;
}

int water_beams_of_kind(const WaterFrame& f, SurfaceKind kind) {
  int n = 0;
  for (const FanRenderer::BeamTruth& t : f.truth) n += t.kind == static_cast<std::uint8_t>(kind);
  return n;
}

// Particle echoes in the slice (within its FWHM) in front of the surfaces.
int water_particles_in_front(const WaterFrame& f) {
  int n = 0;
  for (const FanRenderer::WaterEcho& w : f.water) n += w.in_front && w.elevation_weight >= 0.5;
  return n;
}

// A frame in the middle of the first level pass (the probe at cruise speed).
constexpr std::uint64_t kWaterMidPass = 60;

std::string water_temp_file(const std::string& name, const std::string& text) {
  const std::string p = (std::filesystem::temp_directory_path() / name).string();
  std::ofstream(p) << text;
  return p;
}

bool water_errors_name(const std::vector<std::string>& errs, const std::string& needle) {
  for (const std::string& e : errs)
    if (e.find(needle) != std::string::npos) return true;
  return false;
}

}  // namespace

TEST(SimWater, OffByDefaultNoWaterEchoes) {
  const SimConfig c = quick_sim_config();
  EXPECT_FALSE(c.water.enabled());
  const auto sim = Simulation::create(c);
  FanRenderer r(sim);
  EXPECT_EQ(r.water(), nullptr);
  for (std::uint64_t k : {std::uint64_t{0}, kWaterMidPass, std::uint64_t{200}}) {
    const WaterFrame f = render_water_frame(r, *sim, k);
    EXPECT_EQ(f.water.size(), 0u);
    for (const FanRenderer::BeamTruth& t : f.truth) {
      EXPECT_LT(t.kind, static_cast<std::uint8_t>(SurfaceKind::kParticle));
      EXPECT_EQ(t.behind_range_px, 0.0f);
    }
  }
}

TEST(SimWater, ParticlesShowInTheTruthDeterministicallyBySeed) {
  const auto sim = Simulation::create(water_with_particles());
  FanRenderer a(sim), b(sim);
  const WaterFrame fa = render_water_frame(a, *sim, kWaterMidPass);
  const WaterFrame fb = render_water_frame(b, *sim, kWaterMidPass);
  render_water_frame(b, *sim, kWaterMidPass + 7);  // another frame in between
  const WaterFrame fb2 = render_water_frame(b, *sim, kWaterMidPass);
  EXPECT_EQ(fa.img, fb.img);
  EXPECT_EQ(fa.img, fb2.img);
  ASSERT_EQ(fa.water.size(), fb.water.size());
  const int n = water_particles_in_front(fa);
  const int beams = water_beams_of_kind(fa, SurfaceKind::kParticle);
  std::printf(
      "[ particles ] frame %llu: %d particle echoes in the slice in front of the surfaces "
      "(%zu within reach), %d of %d beams' first echo a particle\n",
      static_cast<unsigned long long>(kWaterMidPass), n, fa.water.size(), beams, a.beams());
  EXPECT_GE(n, 15) << "a few dozen at 4000 per litre";
  EXPECT_LE(n, 100);
  EXPECT_GT(beams, n) << "each particle covers several rendering beams (the lateral width)";
  for (const FanRenderer::BeamTruth& t : fa.truth) {
    if (t.kind != static_cast<std::uint8_t>(SurfaceKind::kParticle)) continue;
    EXPECT_EQ(t.label, kLabelParticle);
    EXPECT_EQ(t.object, kObjectWater);
    EXPECT_GT(t.range_px, 0.0f);
    if (t.behind_range_px > 0) {
      EXPECT_GT(t.behind_range_px, t.range_px);
    }
  }
  // The per-pixel truth marks them too.
  std::vector<std::uint8_t> objects(fa.img.size());
  a.truth_image(nullptr, objects.data());
  EXPECT_GT(std::count(objects.begin(), objects.end(), kObjectWater), 50);
  // Another seed, other particles.
  SimConfig other = water_with_particles();
  other.seed = 2;
  const auto sim2 = Simulation::create(other);
  FanRenderer c(sim2);
  const WaterFrame fc = render_water_frame(c, *sim2, kWaterMidPass);
  ASSERT_FALSE(fc.water.empty());
  EXPECT_NE(fc.water.front().point, fa.water.front().point);
}

TEST(SimWater, ParticlesTurnOverFromFrameToFrame) {
  const auto sim = Simulation::create(water_with_particles());
  FanRenderer r(sim);
  // The same particle in two frames lies within its drift of where it was (current 10 mm/s,
  // drift 5 mm/s per axis: under 1.5 mm in a frame).
  auto kept_share = [](const WaterFrame& a, const WaterFrame& b) {
    int in = 0, kept = 0;
    for (const FanRenderer::WaterEcho& p : a.water) {
      if (p.elevation_weight < 0.5) continue;
      ++in;
      for (const FanRenderer::WaterEcho& q : b.water)
        if (q.elevation_weight >= 0.5 && (q.point - p.point).norm() < 1.5e-3f) {
          ++kept;
          break;
        }
    }
    return in > 0 ? static_cast<double>(kept) / in : 1.0;
  };
  const WaterFrame f0 = render_water_frame(r, *sim, kWaterMidPass),
                   f1 = render_water_frame(r, *sim, kWaterMidPass + 1);
  const double moving = kept_share(f0, f1);
  // The probe held still: only the water's own motion and the turnover (0.1 s lifetime).
  const Eigen::Isometry3d pose =
      sim->trajectory().flange_to_base(seconds_from_ns(sim->frame_time_ns(kWaterMidPass)));
  std::vector<std::uint8_t> img(static_cast<std::size_t>(r.width()) * r.height());
  auto at_rest = [&](std::uint64_t k) {
    WaterFrame f;
    r.render_pose(pose, k, img.data());
    f.water.assign(r.water_echoes(), r.water_echoes() + r.water_echo_count());
    return f;
  };
  const double rest_next = kept_share(at_rest(kWaterMidPass), at_rest(kWaterMidPass + 1));
  const double rest_2s = kept_share(at_rest(kWaterMidPass), at_rest(kWaterMidPass + 60));
  std::printf(
      "[ turnover ] kept into the next frame: %.2f sweeping, %.2f at rest; after 2 s at "
      "rest %.2f\n",
      moving, rest_next, rest_2s);
  EXPECT_LT(moving, 0.5) << "the slice moves 1 mm a frame: most particles are new";
  EXPECT_GT(rest_next, moving) << "at rest more of them stay for a frame";
  EXPECT_LT(rest_2s, 0.05) << "after 20 lifetimes and 20 mm of current they are all new";
}

TEST(SimWater, TheSurfaceStillShowsBehindAParticle) {
  const SimConfig on = bare_water();
  SimConfig off = on;
  off.water = SimWaterConfig{};
  const auto sim_on = Simulation::create(on), sim_off = Simulation::create(off);
  FanRenderer r_on(sim_on), r_off(sim_off);
  int checked = 0;
  for (std::uint64_t k = kWaterMidPass; k < kWaterMidPass + 40 && checked < 20; ++k) {
    const WaterFrame f_on = render_water_frame(r_on, *sim_on, k);
    const WaterFrame f_off = render_water_frame(r_off, *sim_off, k);
    for (int b = 0; b < r_on.beams() && checked < 20; ++b) {
      const FanRenderer::BeamTruth& t = f_on.truth[b];
      if (t.kind != static_cast<std::uint8_t>(SurfaceKind::kParticle) || t.behind_range_px <= 0)
        continue;
      // A particle in the slice centre, well in front of the surface, on this beam's axis.
      const FanRenderer::WaterEcho* p = nullptr;
      for (const FanRenderer::WaterEcho& w : f_on.water)
        if (w.point == t.point) p = &w;
      ASSERT_NE(p, nullptr);
      if (std::fabs(p->beam - b) > 0.5 || p->elevation_weight < 0.9 ||
          t.behind_range_px - t.range_px < 20 || t.amplitude < 0.05)
        continue;
      // No other particle near the surface's echo on this beam (it would add to it).
      bool crowded = false;
      for (const FanRenderer::WaterEcho& w : f_on.water)
        crowded |=
            &w != p && std::fabs(w.beam - b) < 12 && std::fabs(w.range_px - t.behind_range_px) < 12;
      if (crowded) continue;
      const FanRenderer::BeamTruth& s = f_off.truth[b];
      ASSERT_NEAR(s.range_px, t.behind_range_px, 1e-3) << "the surface behind is the same";
      // Each renderer's A-lines are still those of frame k (blurred: the particle's splat is
      // back at about its peak).
      const float* la = r_on.alines() + static_cast<std::size_t>(b) * r_on.samples();
      const float* lb = r_off.alines() + static_cast<std::size_t>(b) * r_off.samples();
      auto peak = [&](const float* line, double r_px) {
        const double j = (r_px - r_on.sample_radius_px(0)) /
                         (r_on.sample_radius_px(1) - r_on.sample_radius_px(0));
        float best = 0;
        for (int s2 = std::max(0, static_cast<int>(j) - 4);
             s2 <= std::min(r_on.samples() - 1, static_cast<int>(j) + 4); ++s2)
          best = std::max(best, line[s2]);
        return best;
      };
      // The particle's echo: its amplitude on top of what is there without it.
      EXPECT_NEAR(peak(la, t.range_px), t.amplitude + peak(lb, t.range_px), 0.35 * t.amplitude)
          << "frame " << k << " beam " << b;
      // The surface behind it: as without the particle, less its small shadow (0.97).
      EXPECT_GT(peak(la, t.behind_range_px), 0.9 * peak(lb, t.behind_range_px))
          << "frame " << k << " beam " << b;
      EXPECT_LE(peak(la, t.behind_range_px), 1.001 * peak(lb, t.behind_range_px));
      ++checked;
    }
  }
  EXPECT_GE(checked, 5) << "particles found on beam axes in front of surfaces";
}

TEST(SimWater, BubblesRiseAtTheirSpeedAndFishSwimAtTheirs) {
  SimWaterConfig w;
  w.bubbles_per_litre = 5;
  w.current_mps = 0;
  w.fish = 2;
  SimSceneConfig scene;
  const Eigen::AlignedBox3d box(Eigen::Vector3d(0.22, 0.12, 0.02),
                                Eigen::Vector3d(0.38, 0.28, 0.07));
  WaterColumn wc(w, scene, box, 1, 1480.0 / 6.5e6);
  // A vertical slice through the tank's middle, looking down, wide enough for everything.
  WaterSlice s;
  s.apex = Eigen::Vector3d(0.3, 0.2, 0.14);
  s.normal = Eigen::Vector3d::UnitX();
  s.centre_dir = -Eigen::Vector3d::UnitZ();
  s.half_angle_rad = 1.57;  // everything below the apex (at the water line)
  s.range_m = 0.5;
  s.body_reach_m = 0.06;  // every fish, the bubbles of 0.12 x 0.4 x 0.14 m (about 34)
  wc.prepare(2.0, s);
  EXPECT_EQ(wc.overflow(), 0u);
  int n_bubbles = 0, n_fish = 0;
  for (int i = 0; i < wc.body_count(); ++i) {
    n_bubbles += wc.body_kind(i) == SurfaceKind::kBubble;
    n_fish += wc.body_kind(i) == SurfaceKind::kFish;
  }
  EXPECT_EQ(n_fish, 2);
  // 5 per litre in the 6.7 litres within reach
  EXPECT_GT(n_bubbles, 15);
  EXPECT_LT(n_bubbles, 60);
  // Bubbles: the same ones 0.04 s later, 10 mm higher (0.25 m/s), same x, y.
  std::vector<Eigen::Vector3d> b0, f0;
  for (int i = 0; i < wc.body_count(); ++i)
    (wc.body_kind(i) == SurfaceKind::kBubble ? b0 : f0).push_back(wc.body_centre(i));
  wc.prepare(2.04, s);
  std::vector<Eigen::Vector3d> b1, f1;
  for (int i = 0; i < wc.body_count(); ++i)
    (wc.body_kind(i) == SurfaceKind::kBubble ? b1 : f1).push_back(wc.body_centre(i));
  int matched = 0;
  for (const Eigen::Vector3d& p : b0) {
    if (p.z() > scene.water_level_m - 0.011) continue;  // leaves the water
    for (const Eigen::Vector3d& q : b1)
      if ((q - (p + Eigen::Vector3d(0, 0, 0.25 * 0.04))).norm() < 1e-9) {
        ++matched;
        break;
      }
  }
  EXPECT_GT(matched, 0);
  EXPECT_GE(matched, static_cast<int>(0.9 * b0.size()) - 3);
  ASSERT_EQ(f0.size(), 2u);
  ASSERT_EQ(f1.size(), 2u);
  for (int i = 0; i < 2; ++i) {
    const double horizontal = (f1[i] - f0[i]).head<2>().norm();
    EXPECT_NEAR(horizontal, 0.05 * 0.04, 2e-5) << "fish " << i << " swims at 0.05 m/s";
    EXPECT_NEAR(f0[i].z(), w.fish_height_m, 2.1e-3);
  }
  // A ray down onto a bubble's top enters it there, the normal pointing back up.
  ASSERT_FALSE(b1.empty());
  const Eigen::Vector3d top = b1.front() + Eigen::Vector3d(0, 0, 0.02);
  WaterHit h;
  ASSERT_TRUE(wc.hit(top, -Eigen::Vector3d::UnitZ(), 0, 1, &h));
  EXPECT_NEAR(h.t, 0.02 - 0.5 * w.bubble_diameter_m, 1e-3);  // maybe another bubble in front
  EXPECT_EQ(h.kind, SurfaceKind::kBubble);
  EXPECT_GT(h.normal.z(), 0.99);
  EXPECT_DOUBLE_EQ(h.transmission, w.bubble_shadow);
}

TEST(SimWater, BubblesAndFishAreFirstEchoesOnSomeBeams) {
  SimConfig c = quick_sim_config();
  c.water.bubbles_per_litre = 150;
  c.water.fish = 2;
  const auto sim = Simulation::create(c);
  FanRenderer r(sim);
  int bubble_beams = 0, fish_beams = 0, fish_frames = 0;
  for (std::uint64_t k = 0; k < sim->frame_count(); k += 3) {
    const WaterFrame f = render_water_frame(r, *sim, k);
    bubble_beams += water_beams_of_kind(f, SurfaceKind::kBubble);
    const int fb = water_beams_of_kind(f, SurfaceKind::kFish);
    fish_beams += fb;
    fish_frames += fb > 0;
    for (const FanRenderer::BeamTruth& t : f.truth)
      if (t.kind == static_cast<std::uint8_t>(SurfaceKind::kFish)) {
        EXPECT_EQ(t.label, kLabelFish);
        EXPECT_EQ(t.object, kObjectWater);
      }
  }
  std::printf(
      "[ bodies ] %d bubble beams, %d fish beams in %d frames with a fish (every 3rd "
      "frame of %llu)\n",
      bubble_beams, fish_beams, fish_frames, static_cast<unsigned long long>(sim->frame_count()));
  EXPECT_GT(bubble_beams, 0);
  EXPECT_GT(fish_frames, 0);
}

TEST(SimWater, ConfigKeysParseAndBadValuesNameTheKey) {
  const ConfigResult ok = load_config(water_temp_file(
      "es_water_ok.toml",
      "[sim.water]\nparticles_per_litre = 3000\nparticle_diameter_m = 0.0003\nbubbles_per_litre "
      "= 50\nfish = 1\nfish_length_m = 0.08\ncurrent_heading_deg = 90\n"));
  ASSERT_TRUE(ok.errors.empty()) << ok.errors.front();
  const SimConfig s = sim_config_for(ok.config);
  EXPECT_DOUBLE_EQ(s.water.particles_per_litre, 3000);
  EXPECT_DOUBLE_EQ(s.water.particle_diameter_m, 0.0003);
  EXPECT_DOUBLE_EQ(s.water.bubbles_per_litre, 50);
  EXPECT_EQ(s.water.fish, 1);
  EXPECT_DOUBLE_EQ(s.water.fish_length_m, 0.08);
  EXPECT_DOUBLE_EQ(s.water.current_heading_deg, 90);
  EXPECT_TRUE(s.water.enabled());
  EXPECT_FALSE(sim_config_for(load_config("").config).water.enabled()) << "off by default";

  struct Bad {
    const char* text;
    const char* key;
  };
  for (const Bad& b :
       {Bad{"particles_per_litre = -1", "sim.water.particles_per_litre"},
        Bad{"particle_diameter_m = 0.01", "sim.water.particle_diameter_m"},
        Bad{"particle_lifetime_s = 0", "sim.water.particle_lifetime_s"},
        Bad{"particle_shadow = 1.5", "sim.water.particle_shadow"},
        Bad{"bubble_rise_mps = \"fast\"", "sim.water.bubble_rise_mps"},
        Bad{"fish = 9", "sim.water.fish"}, Bad{"fish_height_m = 0.5", "sim.water.fish_height_m"},
        Bad{"particle_size = 0.001", "sim.water.particle_size"}}) {
    const ConfigResult r = load_config(
        water_temp_file("es_water_bad.toml", std::string("[sim.water]\n") + b.text + "\n"));
    EXPECT_TRUE(water_errors_name(r.errors, b.key))
        << b.text << ": " << (r.errors.empty() ? "no error" : r.errors.front());
  }
  // validate() names the key too (for SimConfigs built in code).
  SimConfig c = quick_sim_config();
  c.water.bubble_diameter_m = 0;
  EXPECT_NE(c.validate().find("sim.water.bubble_diameter_m"), std::string::npos);
  EXPECT_THROW(Simulation::create(c), std::invalid_argument);
}
