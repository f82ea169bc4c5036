// Simulator image effects, each switched on alone against a bare renderer (one elevation ray,
// no lateral blur, no noise, no background, no attenuation, no reverberation, no multipath):
// attenuation and TGC scale echoes by the dB/cm/MHz law for their depth, the shadow removes
// the bed behind the object, the impedance model scales echoes by |R|, multipath puts an echo
// at the mirror path's range, speckle is Rayleigh, the PSF has the configured axial sigma,
// reverberation repeats at multiples of the range; the per-beam and per-pixel truth name the
// object and part; the screen grab resamples, adds noise, tears and duplicates frames as
// configured; all of it deterministic by seed.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <memory>
#include <vector>

#include "pipeline/config/config.h"
#include "pipeline/geometry/angles.h"
#include "pipeline/sim/fan_renderer.h"
#include "pipeline/sim/screen_grab.h"
#include "pipeline/sim/simulation.h"
#include "pipeline/tools/fan_detect.h"
#include "tests/unit/sim_centre_ray.h"

using namespace echosight;

namespace {

using test::centre_ray;
using test::CentreRay;
using test::find_frame;

// Everything but the geometric echo switched off.
SimConfig bare() {
  SimConfig c = quick_sim_config();
  c.noise = false;
  SimRenderConfig& r = c.render;
  r.elevation_rays = 1;
  r.lateral_beamwidth_deg = 0;
  r.volume_scatter = 0;
  r.ringdown_amp = 0;
  r.reverb_count = 0;
  r.multipath_gain = 0;
  r.attenuation_db_per_cm = 0;
  r.water_attenuation_db_per_cm_mhz2 = 0;
  r.turbidity_attenuation_db_per_cm_mhz = 0;
  r.tgc_db_per_cm = 0;
  c.grab.analog_noise = 0;
  c.grab.torn_probability = 0;
  c.grab.duplicate_probability = 0;
  return c;
}

// The central beam's A-line of frame k.
struct Rendered {
  std::vector<float> line;
  FanRenderer::BeamTruth truth;
  std::vector<std::uint8_t> img;
  double r0 = 0, dr = 0;  // pixel radius of sample 0, pixels per sample
  double sample_of(double r_px) const { return (r_px - r0) / dr; }
  // Largest A-line value within +-half samples of pixel radius r.
  float peak_near(double r_px, double half = 3) const {
    const double j = sample_of(r_px);
    float best = 0;
    for (int s = std::max(0, static_cast<int>(std::floor(j - half)));
         s <=
         std::min<int>(static_cast<int>(line.size()) - 1, static_cast<int>(std::ceil(j + half)));
         ++s)
      best = std::max(best, line[s]);
    return best;
  }
};

Rendered render(const SimConfig& cfg, std::uint64_t k) {
  const auto sim = Simulation::create(cfg);
  FanRenderer r(sim);
  Rendered out;
  out.img.resize(static_cast<std::size_t>(r.width()) * r.height());
  r.render(seconds_from_ns(sim->frame_time_ns(k)), k, out.img.data());
  const int b = r.beams() / 2;
  const float* a = r.alines() + static_cast<std::size_t>(b) * r.samples();
  out.line.assign(a, a + r.samples());
  out.truth = r.beam_truth()[b];
  out.r0 = r.sample_radius_px(0);
  out.dr = r.sample_radius_px(1) - out.r0;
  return out;
}

// Depth below the probe face of pixel radius r (cm): 0.22 mm per pixel.
double depth_cm(const SimConfig& cfg, double r_px) {
  return (r_px - cfg.fan.radius_start_px) * 0.022;
}

double db(double ratio) { return 20.0 * std::log10(ratio); }

}  // namespace

TEST(SimEffects, AttenuationLowersDeepEchoesByTheFrequencyLaw) {
  const SimConfig base = bare();
  const auto sim = Simulation::create(base);
  const CentreRay obj = find_frame(*sim, SurfaceKind::kObject);
  const CentreRay bed = find_frame(*sim, SurfaceKind::kBed);
  ASSERT_GT(depth_cm(base, bed.r_hit_px), depth_cm(base, obj.r_hit_px) + 0.5);
  const Rendered obj0 = render(base, obj.frame), bed0 = render(base, bed.frame);
  // Talc (~ f) alone, then water (~ f^2) alone, each at f and 2f: measured two-way loss in dB
  // against alpha * f^n * 2 * depth.
  struct Case {
    const char* what;
    double water, talc;
    int power;
  };
  for (const Case& cs : {Case{"talc", 0.0, 0.2, 1}, Case{"water", 0.02, 0.0, 2}}) {
    double loss_f[2] = {0, 0};
    for (int m = 0; m < 2; ++m) {
      SimConfig c = base;
      c.render.frequency_mhz = 3.0 * (m + 1);
      c.render.water_attenuation_db_per_cm_mhz2 = cs.water;
      c.render.turbidity_attenuation_db_per_cm_mhz = cs.talc;
      const double f = c.render.frequency_mhz;
      const double alpha = cs.water * f * f + cs.talc * f;  // one way, dB/cm
      double ratio_obj = 0, ratio_bed = 0;
      for (const CentreRay* cr : {&obj, &bed}) {
        const Rendered on = render(c, cr->frame);
        const Rendered& off = cr == &obj ? obj0 : bed0;
        const double measured = -db(on.peak_near(cr->r_hit_px) / off.peak_near(cr->r_hit_px));
        const double expected = 2.0 * alpha * depth_cm(c, cr->r_hit_px);
        std::printf("[ atten ] %s at %.1f MHz, %s at %.2f cm: loss %.2f dB, expected %.2f dB\n",
                    cs.what, f, cr == &obj ? "object" : "bed", depth_cm(c, cr->r_hit_px), measured,
                    expected);
        EXPECT_NEAR(measured, expected, 0.02 * expected + 0.05);
        (cr == &obj ? ratio_obj : ratio_bed) = measured;
      }
      EXPECT_GT(ratio_bed, ratio_obj);  // deeper echoes lose more
      loss_f[m] = ratio_bed;
    }
    // Doubling the frequency: 2x the dB for talc (~ f), 4x for water (~ f^2).
    EXPECT_NEAR(loss_f[1] / loss_f[0], std::pow(2.0, cs.power), 0.05 * std::pow(2.0, cs.power))
        << cs.what;
  }
}

TEST(SimEffects, TgcRaisesDeepEchoesAndTheDefaultTgcCancelsTheWater) {
  const SimConfig base = bare();
  const auto sim = Simulation::create(base);
  const CentreRay bed = find_frame(*sim, SurfaceKind::kBed);
  const Rendered off = render(base, bed.frame);
  SimConfig c = base;
  c.render.tgc_db_per_cm = 1.5;
  const Rendered on = render(c, bed.frame);
  const double gain = db(on.peak_near(bed.r_hit_px) / off.peak_near(bed.r_hit_px));
  EXPECT_GT(gain, 0.0);
  EXPECT_NEAR(gain, 1.5 * depth_cm(c, bed.r_hit_px), 0.05);
  // The shipped values: water at 6.5 MHz both ways less the default TGC leaves < 0.01 dB/cm.
  const SimRenderConfig d;
  c = base;
  c.render.water_attenuation_db_per_cm_mhz2 = d.water_attenuation_db_per_cm_mhz2;
  c.render.frequency_mhz = d.frequency_mhz;
  c.render.tgc_db_per_cm = d.tgc_db_per_cm;
  const Rendered def = render(c, bed.frame);
  EXPECT_NEAR(db(def.peak_near(bed.r_hit_px) / off.peak_near(bed.r_hit_px)), 0.0,
              0.01 * depth_cm(c, bed.r_hit_px));
}

TEST(SimEffects, ShadowRemovesTheBedBehindTheObject) {
  SimConfig base = bare();
  base.render.volume_scatter = 0.01;  // the water behind the object darkens too
  const auto sim = Simulation::create(base);
  const CentreRay obj = find_frame(*sim, SurfaceKind::kObject);
  ASSERT_GT(obj.r_bed_px, obj.r_hit_px + 40);
  const double scatter = base.render.volume_scatter;
  double bed_peak[3], object_peak[3], water_behind[3];
  const double shadows[3] = {1.0, 0.08, 0.0};
  for (int i = 0; i < 3; ++i) {
    SimConfig c = base;
    c.render.shadow = shadows[i];
    const Rendered r = render(c, obj.frame);
    bed_peak[i] = r.peak_near(obj.r_bed_px);
    object_peak[i] = r.peak_near(obj.r_hit_px);
    water_behind[i] =
        r.line[static_cast<std::size_t>(r.sample_of(0.5 * (obj.r_hit_px + obj.r_bed_px)))];
  }
  std::printf("[ shadow ] bed echo behind the object: transmit 1: %.4f, 0.08: %.4f, 0: %.5f\n",
              bed_peak[0], bed_peak[1], bed_peak[2]);
  // The reflector itself is unchanged (but for the scatter just behind its range).
  EXPECT_NEAR(object_peak[1], object_peak[0], 1.01 * scatter);
  EXPECT_NEAR(object_peak[2], object_peak[0], 1.01 * scatter);
  // The bed echo and the water scatter behind scale with the transmitted share.
  EXPECT_NEAR((bed_peak[1] - scatter * 0.08) / (bed_peak[0] - scatter), 0.08, 0.005);
  EXPECT_LT(bed_peak[2], 1e-6);
  EXPECT_NEAR(water_behind[0], scatter, 1e-6);
  EXPECT_NEAR(water_behind[1], 0.08 * scatter, 1e-6);
  EXPECT_LT(water_behind[2], 1e-9);
}

TEST(SimEffects, ImpedanceModelScalesEchoesByTheReflectionCoefficient) {
  SimConfig base = bare();
  base.render.impedance_model = true;
  const auto sim = Simulation::create(base);
  const CentreRay obj = find_frame(*sim, SurfaceKind::kObject);
  const CentreRay bed = find_frame(*sim, SurfaceKind::kBed);
  const double zw = base.render.water_impedance_mrayl;
  auto R = [zw](double z) { return std::fabs((z - zw) / (z + zw)); };
  // Bed echo against gravel impedance: proportional to |R|, zero when matched to water; the
  // object (the reference) keeps its echo.
  const double zs[4] = {1.48, 2.0, 3.6, 8.0};
  double bed_amp[4], obj_amp[4];
  for (int i = 0; i < 4; ++i) {
    SimConfig c = base;
    c.render.gravel_impedance_mrayl = zs[i];
    bed_amp[i] = render(c, bed.frame).peak_near(bed.r_hit_px);
    obj_amp[i] = render(c, obj.frame).peak_near(obj.r_hit_px);
  }
  EXPECT_LT(bed_amp[0], 1e-7);  // impedance matched: no echo
  for (int i = 1; i < 4; ++i) {
    EXPECT_NEAR(obj_amp[i], obj_amp[1], 1e-6);
    EXPECT_NEAR(bed_amp[i] / bed_amp[1], R(zs[i]) / R(zs[1]), 1e-3 * R(zs[i]) / R(zs[1]));
  }
  // Bed vs object brightness: the model's ratio over the plain reflectivities' ratio is
  // (R(gravel) / R(object)) / (gravel_reflectivity / object_reflectivity).
  SimConfig plain = base;
  plain.render.impedance_model = false;
  const double ratio_plain = render(plain, bed.frame).peak_near(bed.r_hit_px) /
                             render(plain, obj.frame).peak_near(obj.r_hit_px);
  const double ratio_model = bed_amp[2] / obj_amp[2];
  const double expected = (R(3.6) / R(base.render.object_impedance_mrayl)) /
                          (base.render.gravel_reflectivity / base.render.object_reflectivity);
  EXPECT_NEAR(ratio_model / ratio_plain, expected, 1e-3 * expected);
}

TEST(SimEffects, MultipathEchoAtTheMirrorPathRange) {
  SimConfig base = bare();
  const auto sim = Simulation::create(base);
  // A frame whose central ray's specular bounce off the object lands on something in range
  // (computed here independently of the renderer).
  CentreRay found;
  double mirror_px = 0;
  for (std::uint64_t k = 0; k < sim->frame_count() && mirror_px == 0; ++k) {
    const CentreRay c = centre_ray(*sim, k);
    if (!c.cast.first.hit || c.cast.first.kind != SurfaceKind::kObject) continue;
    Eigen::Vector3d n = c.cast.first.normal;
    if (n.dot(c.dir) > 0) n = -n;
    if (-n.dot(c.dir) > 0.9) continue;  // head-on: the bounce goes straight back
    const Eigen::Vector3d p = c.origin + c.cast.first.t * c.dir;
    const Eigen::Vector3d r = c.dir - 2.0 * c.dir.dot(n) * n;
    RayCast mp;
    sim->scene().cast(p + 1e-6 * n, r, 0.0, c.t1 - c.cast.first.t, &mp);
    if (!mp.first.hit || std::fabs(mp.first.normal.dot(r)) < 0.5) continue;
    const double range_px = (c.cast.first.t + 1e-6 + mp.first.t) / c.mpp;
    if (range_px > sim->rig().fan.radius_stop_px - 10 || range_px < c.r_hit_px + 20) continue;
    found = c;
    mirror_px = range_px;
  }
  ASSERT_GT(mirror_px, 0) << "no frame with an in-range multipath bounce";
  const Rendered off = render(base, found.frame);
  SimConfig c = base;
  c.render.multipath_gain = 1.0;
  const Rendered on = render(c, found.frame);
  EXPECT_EQ(off.truth.multipath_range_px, 0.0f);
  EXPECT_NEAR(on.truth.multipath_range_px, mirror_px, 0.05);
  EXPECT_GT(on.truth.multipath_amplitude, 0.0f);
  // What multipath adds to the A-line peaks at the mirror range, nowhere else.
  int best = 0;
  for (std::size_t s = 0; s < on.line.size(); ++s)
    if (on.line[s] - off.line[s] > on.line[best] - off.line[best]) best = static_cast<int>(s);
  std::printf(
      "[ multipath ] frame %llu: first echo %.1f px, mirror path %.1f px, added peak %.1f px\n",
      static_cast<unsigned long long>(found.frame), found.r_hit_px, mirror_px,
      on.r0 + best * on.dr);
  EXPECT_NEAR(on.r0 + best * on.dr, mirror_px, 1.0);
  EXPECT_GT(on.line[best] - off.line[best], 0.5f * on.truth.multipath_amplitude);
  EXPECT_NEAR(on.peak_near(found.r_hit_px), off.peak_near(found.r_hit_px), 1e-6);
}

TEST(SimEffects, SpeckleHasRayleighStatistics) {
  SimConfig c = bare();
  c.noise = true;
  c.render.electronic_noise = 0;
  c.render.volume_scatter = 0.1;  // uniform water echo, well inside the display range
  c.render.dynamic_range_db = 80;
  const auto sim = Simulation::create(c);
  const CentreRay bed = find_frame(*sim, SurfaceKind::kBed);
  const Rendered r = render(c, bed.frame);
  const FanGeometry& fan = c.fan;
  std::vector<double> a;
  for (int y = static_cast<int>(fan.origin_y_px + fan.radius_start_px + 10);
       y < static_cast<int>(fan.origin_y_px + bed.r_hit_px - 45); ++y)
    for (int x = static_cast<int>(fan.origin_x_px) - 60; x < static_cast<int>(fan.origin_x_px) + 60;
         ++x) {
      const int g = r.img[static_cast<std::size_t>(y) * fan.image_width + x];
      a.push_back(
          std::pow(10.0, (g / 255.0 - 1.0) * c.render.dynamic_range_db / 20.0));  // undo log
    }
  ASSERT_GT(a.size(), 10000u);
  double mean = 0, var = 0;
  for (double v : a) mean += v / a.size();
  for (double v : a) var += (v - mean) * (v - mean) / a.size();
  std::size_t below = 0;
  for (double v : a) below += v < mean;
  const double ratio = mean / std::sqrt(var);
  const double rayleigh = std::sqrt(kPi / 2) / std::sqrt(2 - kPi / 2);  // 1.913
  std::printf(
      "[ speckle ] %zu pixels: mean / std %.3f (Rayleigh %.3f), below the mean %.3f (%.3f)\n",
      a.size(), ratio, rayleigh, static_cast<double>(below) / a.size(), 1 - std::exp(-kPi / 4));
  EXPECT_NEAR(ratio, rayleigh, 0.04);
  EXPECT_NEAR(mean, 0.1, 0.005);  // unit-mean speckle
  EXPECT_NEAR(static_cast<double>(below) / a.size(), 1 - std::exp(-kPi / 4), 0.01);
}

TEST(SimEffects, AxialPsfHasTheConfiguredSigma) {
  const SimConfig base = bare();
  const auto sim = Simulation::create(base);
  const CentreRay obj = find_frame(*sim, SurfaceKind::kObject);
  for (double sigma_m : {0.25e-3, 0.6e-3}) {
    SimConfig c = base;
    c.render.axial_sigma_m = sigma_m;
    const Rendered r = render(c, obj.frame);
    const double j = r.sample_of(obj.r_hit_px);
    const double m_per_sample = r.dr * 0.22e-3;
    const int half = static_cast<int>(std::ceil(5 * sigma_m / m_per_sample));
    double s0 = 0, s1 = 0, s2 = 0;
    for (int s = static_cast<int>(j) - half; s <= static_cast<int>(j) + half; ++s) {
      s0 += r.line[s];
      s1 += r.line[s] * s;
    }
    const double mu = s1 / s0;
    for (int s = static_cast<int>(j) - half; s <= static_cast<int>(j) + half; ++s)
      s2 += r.line[s] * (s - mu) * (s - mu);
    const double measured = std::sqrt(s2 / s0) * m_per_sample;
    std::printf("[ psf ] axial sigma %.2f mm: measured %.3f mm, centre %.2f samples off\n",
                sigma_m * 1e3, measured * 1e3, mu - j);
    EXPECT_NEAR(measured, sigma_m, 0.03 * sigma_m);
    EXPECT_NEAR(mu, j, 0.1);  // centred on the true range
  }
}

TEST(SimEffects, ReverberationRepeatsAtMultiplesOfTheRange) {
  SimConfig base = bare();
  base.trajectory.probe_height_m = 0.075;  // shallow enough for the 3rd copy to be in range
  const auto sim = Simulation::create(base);
  const CentreRay obj = find_frame(*sim, SurfaceKind::kObject);
  const double r0 = base.fan.radius_start_px;
  const double d = obj.r_hit_px - r0;  // pixels below the face
  ASSERT_LT(r0 + 3 * d, base.fan.radius_stop_px - 5);
  const Rendered off = render(base, obj.frame);
  SimConfig c = base;
  c.render.reverb_count = 2;
  const Rendered on = render(c, obj.frame);
  const double a0 = on.truth.amplitude;
  double expected = a0;
  for (int m = 2; m <= 3; ++m) {
    const double rm = r0 + m * d;
    const double j = on.sample_of(rm);
    int best = static_cast<int>(j);
    for (int s = static_cast<int>(j) - 8; s <= static_cast<int>(j) + 8; ++s)
      if (on.line[s] - off.line[s] > on.line[best] - off.line[best]) best = s;
    expected *= c.render.reverb_coeff * a0;
    const double added = on.line[best] - off.line[best];
    std::printf("[ reverb ] copy %d: expected at %.1f px, peak at %.1f px, %.4f (expected %.4f)\n",
                m, rm, on.r0 + best * on.dr, added, expected);
    EXPECT_NEAR(on.r0 + best * on.dr, rm, 0.6);
    EXPECT_NEAR(added / off.peak_near(obj.r_hit_px), expected / a0, 0.04 * expected / a0);
  }
  EXPECT_NEAR(on.peak_near(obj.r_hit_px), off.peak_near(obj.r_hit_px), 1e-6);
}

TEST(SimEffects, TruthNamesTheObjectAndPartOfEachEcho) {
  SimConfig c = quick_sim_config();  // every effect on, as shipped
  c.scene.ship = true;  // on the sweep line ahead of the airplane, so the central beam crosses it
  c.scene.ship_x_m = 0.12;
  c.scene.ship_y_m = 0.20;
  c.scene.ship_yaw_deg = 0;
  c.trajectory.pass_length_scale = 1.0;
  const auto sim = Simulation::create(c);
  FanRenderer r(sim);
  std::vector<std::uint8_t> img(static_cast<std::size_t>(r.width()) * r.height());
  std::vector<std::uint8_t> labels(img.size()), objects(img.size());
  const FanGeometry& fan = c.fan;
  struct Want {
    SurfaceKind kind;
    std::uint8_t object;
    int label;  // -1: any of the object's
  };
  for (const Want& w : {Want{SurfaceKind::kObject, kObjectAirplane, kLabelBody},
                        Want{SurfaceKind::kObject, kObjectShip, -1},
                        Want{SurfaceKind::kBed, kObjectNone, kLabelNone}}) {
    const CentreRay cr = find_frame(*sim, w.kind, w.object, w.label);
    r.render(seconds_from_ns(sim->frame_time_ns(cr.frame)), cr.frame, img.data());
    const FanRenderer::BeamTruth& t = r.beam_truth()[r.beams() / 2];
    EXPECT_EQ(t.kind, static_cast<std::uint8_t>(w.kind));
    EXPECT_EQ(t.object, w.object);
    EXPECT_EQ(t.label, cr.cast.first.label);
    if (w.object == kObjectShip) {
      EXPECT_GE(t.label, kLabelHull);
      EXPECT_LE(t.label, kLabelFunnel);
    }
    EXPECT_NEAR(t.range_px, cr.r_hit_px, 0.05);
    EXPECT_LT(sim->scene().distance(t.point.cast<double>()), 2e-5);
    EXPECT_EQ(sim->scene().label_at(t.point.cast<double>()), t.label);
    // Per pixel: the echo's pixel on the central column carries it; the water above does not.
    r.truth_image(labels.data(), objects.data());
    const int x = static_cast<int>(fan.origin_x_px);
    const auto at = [&](double rad) {
      return static_cast<std::size_t>(std::lround(fan.origin_y_px + rad)) * fan.image_width + x;
    };
    EXPECT_EQ(labels[at(cr.r_hit_px)], t.label);
    EXPECT_EQ(objects[at(cr.r_hit_px)], w.object);
    EXPECT_EQ(labels[at(cr.r_hit_px - 15)], FanRenderer::kNoEcho);
    EXPECT_EQ(objects[at(fan.radius_start_px + 2)], FanRenderer::kNoEcho);
  }
}

TEST(SimEffects, EveryEffectOnIsDeterministicBySeed) {
  SimConfig c = quick_sim_config();
  c.render.impedance_model = true;
  c.render.turbidity_attenuation_db_per_cm_mhz = 0.2;
  c.grab.scanner_scale = 1.25;
  c.grab.torn_probability = 0.2;
  c.grab.duplicate_probability = 0.2;
  SimConfig other = c;
  other.seed = c.seed + 1;
  const auto a = Simulation::create(c), b = Simulation::create(c), o = Simulation::create(other);
  ScreenGrab ga(a), gb(b), go(o);
  const std::size_t n = static_cast<std::size_t>(ga.width()) * ga.height();
  std::vector<std::uint8_t> a1(n), a2(n), b1(n), o1(n);
  for (std::uint64_t k : {40u, 41u, 42u, 43u, 44u, 45u}) {
    ga.grab(k, a1.data());
    const FanRenderer::BeamTruth ta = ga.renderer().beam_truth()[ga.renderer().beams() / 2];
    gb.grab(k, b1.data());
    go.grab(k, o1.data());
    ga.grab(k + 7, a2.data());
    ga.grab(k, a2.data());  // nothing carried over from the frame before
    EXPECT_EQ(a1, b1) << k;
    EXPECT_EQ(a1, a2) << k;
    const FanRenderer::BeamTruth& tb = gb.renderer().beam_truth()[gb.renderer().beams() / 2];
    EXPECT_EQ(ta.range_px, tb.range_px);
    EXPECT_EQ(ta.amplitude, tb.amplitude);
    EXPECT_EQ(ta.label, tb.label);
    EXPECT_EQ(ta.object, tb.object);
    EXPECT_EQ(ta.multipath_range_px, tb.multipath_range_px);
    std::size_t differ = 0;
    for (std::size_t i = 0; i < n; ++i) differ += a1[i] != o1[i];
    EXPECT_GT(differ, n / 10);
  }
  EXPECT_EQ(a->frames_torn(), b->frames_torn());
  EXPECT_EQ(a->frames_duplicated(), b->frames_duplicated());
}

TEST(SimScreenGrab, ResamplesTheScannerDisplayToTheGrabbedFrame) {
  SimConfig c = bare();
  c.render.volume_scatter = 0.0065;
  const auto one = Simulation::create(c);
  const CentreRay obj = find_frame(*one, SurfaceKind::kObject);
  c.grab.scanner_scale = 1.25;  // e.g. a 1025 x 770 display grabbed at 820 x 616
  const auto sim = Simulation::create(c);
  ScreenGrab g(sim);
  ASSERT_EQ(g.width(), c.fan.image_width);
  ASSERT_EQ(g.height(), c.fan.image_height);
  EXPECT_EQ(g.renderer().width(), 1025);
  EXPECT_EQ(g.renderer().height(), 770);
  std::vector<std::uint8_t> img(static_cast<std::size_t>(g.width()) * g.height());
  g.grab(obj.frame, img.data());
  // The echo lands where the grabbed frame's geometry says (same rig for the pipeline).
  const FanRenderer::BeamTruth& t = g.renderer().beam_truth()[g.renderer().beams() / 2];
  EXPECT_NEAR(t.range_px / 1.25, obj.r_hit_px, 0.05);
  int best = 0, peak_r = 0;
  const int x = static_cast<int>(c.fan.origin_x_px);
  for (int rr = static_cast<int>(c.fan.radius_start_px) + 10; rr < c.fan.radius_stop_px; ++rr) {
    const int v = img[static_cast<std::size_t>(c.fan.origin_y_px + rr) * g.width() + x];
    if (v > best) {
      best = v;
      peak_r = rr;
    }
  }
  EXPECT_LE(std::fabs(peak_r - obj.r_hit_px), 1.0);
  EXPECT_GT(best, 200);
  // Overlay text resampled: grey levels between its ink and the black appear (anti-aliasing);
  // drawn at scale 1 the text has its ink level only.
  int mixed = 0;
  for (int y = 0; y < 60; ++y)
    for (int xx = 0; xx < 200; ++xx) {
      const int v = img[static_cast<std::size_t>(y) * g.width() + xx];
      mixed += v > 20 && v < 180;
    }
  EXPECT_GT(mixed, 50);
  ScreenGrab g1(one);
  g1.grab(obj.frame, img.data());
  int mixed1 = 0;
  for (int y = 0; y < 60; ++y)
    for (int xx = 0; xx < 200; ++xx) {
      const int v = img[static_cast<std::size_t>(y) * g.width() + xx];
      mixed1 += v > 20 && v < 180;
    }
  EXPECT_EQ(mixed1, 0);
}

TEST(SimScreenGrab, AnalogNoiseTornAndDuplicatedFramesAsConfigured) {
  SimConfig c = quick_sim_config();
  c.grab.analog_noise = 0;
  c.grab.torn_probability = 0.05;
  c.grab.duplicate_probability = 0.05;
  const auto sim = Simulation::create(c);
  const std::uint64_t n = sim->frame_count();
  std::printf("[ grab ] %llu frames: %llu torn, %llu duplicated\n",
              static_cast<unsigned long long>(n),
              static_cast<unsigned long long>(sim->frames_torn()),
              static_cast<unsigned long long>(sim->frames_duplicated()));
  // Counts near the probabilities (binomial, 4 sigma), and they match the per-frame flags.
  for (std::uint64_t count : {sim->frames_torn(), sim->frames_duplicated()})
    EXPECT_NEAR(static_cast<double>(count), 0.05 * n, 4 * std::sqrt(0.05 * 0.95 * n));
  std::uint64_t torn = 0, dup = 0, first_torn = 0, first_dup = 0;
  for (std::uint64_t k = 0; k < n; ++k) {
    if (sim->frame_tear_row(k) > 0 && !torn++) first_torn = k;
    if (sim->frame_duplicated(k) && !dup++) first_dup = k;
    EXPECT_FALSE(sim->frame_tear_row(k) > 0 && sim->frame_duplicated(k));
  }
  EXPECT_EQ(torn, sim->frames_torn());
  EXPECT_EQ(dup, sim->frames_duplicated());
  EXPECT_EQ(sim->frame_tear_row(0), 0);
  EXPECT_FALSE(sim->frame_duplicated(0));
  ASSERT_GT(first_torn, 0u);
  ASSERT_GT(first_dup, 0u);

  // Noise-free pictures of the frames (the plain renderer) to compare the grabs against.
  SimConfig clean = c;
  clean.grab.torn_probability = clean.grab.duplicate_probability = 0;
  const auto ref = Simulation::create(clean);
  FanRenderer rr(ref);
  ScreenGrab g(sim);
  const std::size_t px = static_cast<std::size_t>(g.width()) * g.height();
  std::vector<std::uint8_t> got(px), now(px), before(px);
  auto picture = [&](std::uint64_t k, std::vector<std::uint8_t>* out) {
    rr.render(seconds_from_ns(ref->frame_time_ns(k)), k, out->data());
  };
  // Duplicated: frame k shows frame k - 1.
  g.grab(first_dup, got.data());
  picture(first_dup - 1, &before);
  EXPECT_EQ(got, before);
  // Torn: rows above the tear from frame k, from the tear down frame k - 1.
  const int tear = sim->frame_tear_row(first_torn);
  g.grab(first_torn, got.data());
  picture(first_torn, &now);
  picture(first_torn - 1, &before);
  const std::size_t split = static_cast<std::size_t>(tear) * g.width();
  EXPECT_TRUE(std::equal(got.begin(), got.begin() + split, now.begin()));
  EXPECT_TRUE(std::equal(got.begin() + split, got.end(), before.begin() + split));
  EXPECT_FALSE(std::equal(got.begin() + split, got.end(), now.begin() + split));

  // Analog noise: grey-level sigma as configured where the picture is mid-grey.
  SimConfig noisy = clean;
  noisy.grab.analog_noise = 2.0;
  const auto ns = Simulation::create(noisy);
  ScreenGrab gn(ns);
  const std::uint64_t k = first_torn;
  gn.grab(k, got.data());
  picture(k, &now);
  double s = 0, s2 = 0;
  std::size_t m = 0, outside_lit = 0, outside = 0;
  for (std::size_t i = 0; i < px; ++i) {
    const int x = static_cast<int>(i % g.width()), y = static_cast<int>(i / g.width());
    if (!c.fan.contains(x, y)) {
      if (now[i] == 0) {
        ++outside;
        outside_lit += got[i] != 0;
      }
      continue;
    }
    if (now[i] < 10 || now[i] > 245) continue;
    const double d = static_cast<double>(got[i]) - now[i];
    s += d;
    s2 += d * d;
    ++m;
  }
  const double mean = s / m, sd = std::sqrt(s2 / m - mean * mean);
  std::printf("[ grab ] analog noise 2.0: measured mean %.3f, sigma %.3f over %zu pixels\n", mean,
              sd, m);
  EXPECT_NEAR(mean, 0.0, 0.05);
  EXPECT_NEAR(sd, std::sqrt(4.0 + 1.0 / 12), 0.1);  // + the rounding to grey levels
  // Clipped at black: about 40 % of the black surround lit (N(0, 2) >= 0.5).
  EXPECT_NEAR(static_cast<double>(outside_lit) / outside, 0.5 * std::erfc(0.25 / std::sqrt(2.0)),
              0.02);
}

TEST(SimScreenGrab, FanDetectFindsTheFanInDefaultGrabbedFrames) {
  // The shipped grab (analog noise on the black surround, the odd torn or duplicated frame),
  // at scale 1 and with a 1.25 display scaling: fan-detect still recovers the [fan] geometry.
  for (double scale : {1.0, 1.25}) {
    SimConfig c = quick_sim_config();
    c.grab.scanner_scale = scale;
    const auto sim = Simulation::create(c);
    ScreenGrab g(sim);
    std::vector<cv::Mat> frames;
    for (int i = 0; i < 24; ++i) {
      cv::Mat m(g.height(), g.width(), CV_8UC1);
      g.grab(static_cast<std::uint64_t>(i) * (sim->frame_count() / 24), m.data);
      frames.push_back(m);
    }
    std::string report;
    const FanGeometry got = detect_fan(frames, &report);
    SCOPED_TRACE(report);
    const FanGeometry& want = c.fan;
    ASSERT_EQ(got.kind, FanGeometry::Kind::kConvex) << "scale " << scale;
    EXPECT_NEAR(got.origin_x_px, want.origin_x_px, 1.5) << "scale " << scale;
    EXPECT_NEAR(got.origin_y_px, want.origin_y_px, 1.5) << "scale " << scale;
    EXPECT_NEAR(got.angle_min_rad, want.angle_min_rad, 0.3 * kPi / 180) << "scale " << scale;
    EXPECT_NEAR(got.angle_max_rad, want.angle_max_rad, 0.3 * kPi / 180) << "scale " << scale;
    EXPECT_NEAR(got.radius_start_px, want.radius_start_px, 1.5) << "scale " << scale;
    EXPECT_NEAR(got.radius_stop_px, want.radius_stop_px, 2.0) << "scale " << scale;
  }
}

TEST(SimEffects, ConfigKeysReachTheModel) {
  const auto p = std::filesystem::temp_directory_path() / "es_sim_effects.toml";
  std::ofstream(p)
      << "[sim.render]\nfrequency_mhz = 3.5\nwater_attenuation_db_per_cm_mhz2 = 0.003\n"
         "turbidity_attenuation_db_per_cm_mhz = 0.25\ntgc_db_per_cm = 0.5\n"
         "impedance_model = true\nwater_impedance_mrayl = 1.5\n"
         "object_impedance_mrayl = 2.5\ngravel_impedance_mrayl = 4.0\n"
         "wall_impedance_mrayl = 3.0\nmultipath_gain = 0.5\nshadow = 0.2\n"
         "reverb_count = 3\naxial_sigma_m = 0.0004\nelectronic_noise = 0.01\n"
         "[sim.grab]\nscanner_scale = 1.25\nanalog_noise = 2.5\n"
         "torn_probability = 0.01\nduplicate_probability = 0.02\n";
  const ConfigResult r = load_config(p.string());
  ASSERT_TRUE(r.errors.empty()) << r.errors.front();
  const SimRenderConfig& rc = r.config.sim.render;
  EXPECT_EQ(rc.frequency_mhz, 3.5);
  EXPECT_EQ(rc.water_attenuation_db_per_cm_mhz2, 0.003);
  EXPECT_EQ(rc.turbidity_attenuation_db_per_cm_mhz, 0.25);
  EXPECT_EQ(rc.tgc_db_per_cm, 0.5);
  EXPECT_TRUE(rc.impedance_model);
  EXPECT_EQ(rc.water_impedance_mrayl, 1.5);
  EXPECT_EQ(rc.object_impedance_mrayl, 2.5);
  EXPECT_EQ(rc.gravel_impedance_mrayl, 4.0);
  EXPECT_EQ(rc.wall_impedance_mrayl, 3.0);
  EXPECT_EQ(rc.multipath_gain, 0.5);
  EXPECT_EQ(rc.shadow, 0.2);
  EXPECT_EQ(rc.reverb_count, 3);
  EXPECT_EQ(rc.axial_sigma_m, 0.0004);
  EXPECT_EQ(rc.electronic_noise, 0.01);
  const SimGrabConfig& g = r.config.sim.grab;
  EXPECT_EQ(g.scanner_scale, 1.25);
  EXPECT_EQ(g.analog_noise, 2.5);
  EXPECT_EQ(g.torn_probability, 0.01);
  EXPECT_EQ(g.duplicate_probability, 0.02);
  // Out of range: the error names the key.
  std::ofstream(p) << "[sim.grab]\nscanner_scale = 5\n";
  const ConfigResult bad = load_config(p.string());
  ASSERT_FALSE(bad.errors.empty());
  EXPECT_NE(bad.errors.front().find("sim.grab.scanner_scale"), std::string::npos)
      << bad.errors.front();
  std::ofstream(p) << "[sim.grab]\ntorn_probability = 0.3\nduplicate_probability = 0.3\n";
  const ConfigResult sum = load_config(p.string());
  ASSERT_FALSE(sum.errors.empty());
  EXPECT_NE(sum.errors.front().find("torn_probability"), std::string::npos) << sum.errors.front();
}
