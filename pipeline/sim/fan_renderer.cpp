#include "pipeline/sim/fan_renderer.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <stdexcept>

#include "pipeline/geometry/angles.h"
#include "pipeline/sim/scanner_overlay.h"
#include "pipeline/sim/sim_random.h"

namespace echosight {

FanGeometry scaled_fan(const FanGeometry& f, double s) {
  // Pixel edges scale: grabbed pixel x spans [x, x + 1) in edge coordinates, display pixels
  // [s x, s (x + 1)); centres sit at +0.5, hence the (s - 1) / 2 shift of the centre coordinates.
  FanGeometry n = f;
  const double c = 0.5 * (s - 1.0);
  n.image_width = static_cast<int>(std::ceil(f.image_width * s - 1e-9));
  n.image_height = static_cast<int>(std::ceil(f.image_height * s - 1e-9));
  n.origin_x_px = s * f.origin_x_px + c;
  n.origin_y_px = s * f.origin_y_px + c;
  n.radius_start_px = s * f.radius_start_px;
  n.radius_stop_px = s * f.radius_stop_px;
  return n;
}

Eigen::Affine3d scaled_image_to_probe(const Eigen::Affine3d& image_to_probe, double s) {
  // Display pixel u is grabbed pixel (u - (s - 1) / 2) / s.
  Eigen::Affine3d displayToImage = Eigen::Affine3d::Identity();
  displayToImage.linear().diagonal() = Eigen::Vector3d(1.0 / s, 1.0 / s, 1.0);
  displayToImage.translation() = Eigen::Vector3d(-0.5 * (s - 1.0) / s, -0.5 * (s - 1.0) / s, 0);
  return image_to_probe * displayToImage;
}

FanRenderer::FanRenderer(std::shared_ptr<const Simulation> sim, double display_scale)
    : sim_(std::move(sim)), rc_(sim_->config().render) {
  const SimConfig& c = sim_->config();
  if (!(display_scale >= 1.0 && display_scale <= 4.0))
    throw std::invalid_argument("sim: FanRenderer display scale must be in [1, 4]");
  const FanGeometry fan = scaled_fan(c.fan, display_scale);
  const Eigen::Affine3d image_to_probe = scaled_image_to_probe(c.image_to_probe, display_scale);
  if (fan.kind != FanGeometry::Kind::kConvex)
    throw std::invalid_argument("sim: FanRenderer renders convex fans only");
  w_ = fan.image_width;
  h_ = fan.image_height;
  noise_ = c.noise;
  seed_ = c.seed;
  r0_ = fan.radius_start_px;
  r_stop_ = fan.radius_stop_px;
  dr_ = rc_.aline_step_px;
  depth_scale_ = rc_.scanner_speed_of_sound_mps / rc_.speed_of_sound_mps;
  const double span = fan.angle_max_rad - fan.angle_min_rad;
  // Auto: two beams per pixel of arc at mid-range (about one per pixel at the deepest row).
  beams_ = rc_.render_beams > 0
               ? rc_.render_beams
               : static_cast<int>(std::ceil(2.0 * span * 0.5 * (r0_ + r_stop_))) | 1;
  elev_ = rc_.elevation_rays;
  // One sample past radius_stop for the bilinear taps, padded to a multiple of 8 (blur_beams).
  samples_ = (static_cast<int>(std::ceil((r_stop_ - r0_) / dr_)) + 2 + 7) / 8 * 8;

  // Per-beam rays in the probe frame: the pixel apex and direction through ImageToProbe.
  const Eigen::Matrix3d L = image_to_probe.linear();
  origin_p_.resize(static_cast<std::size_t>(beams_));
  dir_p_.resize(static_cast<std::size_t>(beams_));
  m_per_px_.resize(static_cast<std::size_t>(beams_));
  double mean_mpp = 0;
  for (int b = 0; b < beams_; ++b) {
    double sx, sy, dx, dy;
    fan.beam(b, beams_, &sx, &sy, &dx, &dy);
    const Eigen::Vector3d dv = L * Eigen::Vector3d(dx, dy, 0);
    origin_p_[b] = image_to_probe * Eigen::Vector3d(sx, sy, 0);
    m_per_px_[b] = dv.norm();
    dir_p_[b] = dv / m_per_px_[b];
    mean_mpp += m_per_px_[b] / beams_;
  }
  // Elevation rays: parallel, spread across the slice's FWHM, Gaussian weights.
  const Eigen::Vector3d normal = L.col(0).cross(L.col(1)).normalized();
  const double sigma_e = std::max(rc_.slice_thickness_m / 2.3548, 1e-12);
  double wsum = 0;
  for (int k = 0; k < elev_; ++k) {
    const double off =
        elev_ == 1 ? 0.0 : rc_.slice_thickness_m * (static_cast<double>(k) / (elev_ - 1) - 0.5);
    elev_offset_p_.push_back(off * normal);
    elev_weight_.push_back(std::exp(-0.5 * off * off / (sigma_e * sigma_e)));
    wsum += elev_weight_.back();
  }
  for (double& w : elev_weight_) w /= wsum;

  // Lateral blur: two box passes of width 2h+1 make a triangle of FWHM about 2h+1 beams.
  const double beam_step_deg = span / (beams_ - 1) * 180.0 / kPi;
  blur_half_ = static_cast<int>(std::lround(0.5 * (rc_.lateral_beamwidth_deg / beam_step_deg - 1)));
  blur_half_ = std::clamp(blur_half_, 0, beams_ / 4);

  const std::size_t n = static_cast<std::size_t>(beams_) * static_cast<std::size_t>(samples_);
  aline_.reset(new float[n]());
  scratch_.reset(new float[2 * static_cast<std::size_t>(2 * blur_half_ + 2) * samples_]());
  acc_.reset(new double[2 * static_cast<std::size_t>(samples_)]());
  background_.reset(new float[static_cast<std::size_t>(samples_)]);
  scatter_.reset(new float[static_cast<std::size_t>(samples_)]);
  attenuation_.reset(new float[static_cast<std::size_t>(samples_)]);
  // Sample j lies (j * dr) pixels below the face, i.e. j * dr * m/px / depth_scale metres.
  const double m_per_sample = dr_ * mean_mpp / depth_scale_;
  // Net two-way loss: other losses + water (~ f^2) and talc (~ f) both ways - the TGC.
  const double f = rc_.frequency_mhz;
  const double net_db_per_cm = rc_.attenuation_db_per_cm +
                               2.0 * (rc_.water_attenuation_db_per_cm_mhz2 * f * f +
                                      rc_.turbidity_attenuation_db_per_cm_mhz * f) -
                               rc_.tgc_db_per_cm;
  for (int j = 0; j < samples_; ++j) {
    const double depth_m = j * m_per_sample;
    attenuation_[j] = static_cast<float>(std::pow(10.0, -net_db_per_cm * depth_m * 100.0 / 20.0));
    scatter_[j] = static_cast<float>(rc_.volume_scatter * attenuation_[j]);
    background_[j] =
        static_cast<float>(scatter_[j] + rc_.ringdown_amp * std::exp(-depth_m / rc_.ringdown_m));
  }
  // Echo strengths: as configured, or scaled by the pressure reflection coefficient
  // R = (Z - Zw) / (Z + Zw) relative to the object's (so the object keeps its grey levels).
  refl_object_ = rc_.object_reflectivity;
  refl_gravel_ = rc_.gravel_reflectivity;
  refl_wall_ = rc_.wall_reflectivity;
  if (rc_.impedance_model) {
    const double zw = rc_.water_impedance_mrayl;
    auto R = [zw](double z) { return std::fabs((z - zw) / (z + zw)); };
    const double ro = R(rc_.object_impedance_mrayl);
    refl_gravel_ = rc_.object_reflectivity * R(rc_.gravel_impedance_mrayl) / ro;
    refl_wall_ = rc_.object_reflectivity * R(rc_.wall_impedance_mrayl) / ro;
  }
  truth_.reset(new BeamTruth[static_cast<std::size_t>(beams_)]);

  // Axial PSF in samples (the scanner's depth axis is stretched by depth_scale too).
  const double sigma_s = rc_.axial_sigma_m / m_per_sample;
  axial_sigma_px_ = sigma_s * dr_;
  kernel_half_ = static_cast<int>(std::ceil(4.0 * sigma_s));
  const int taps = 2 * kernel_half_ + 1;
  kernel_.reset(new float[static_cast<std::size_t>(kPhases * taps)]);
  for (int p = 0; p < kPhases; ++p)
    for (int m = 0; m < taps; ++m) {
      const double x = (m - kernel_half_) - static_cast<double>(p) / kPhases;
      kernel_[p * taps + m] = static_cast<float>(std::exp(-0.5 * x * x / (sigma_s * sigma_s)));
    }
  tail_decay_ = std::exp(-m_per_sample / rc_.gravel_tail_m);
  tail_rise_ = std::exp(-1.0 / sigma_s);

  // Pixel taps: every pixel the fan contains, its (beam, sample) bilinear corner and weights.
  std::vector<PixelTap> taps_v;
  taps_v.reserve(static_cast<std::size_t>(w_) * h_ / 2);
  for (int y = 0; y < h_; ++y)
    for (int x = 0; x < w_; ++x) {
      if (!fan.contains(x, y)) continue;
      const double dx = x - fan.origin_x_px, dy = y - fan.origin_y_px;
      const double r = std::hypot(dx, dy), a = std::atan2(dx, dy);
      const double fb = (a - fan.angle_min_rad) / span * (beams_ - 1);
      const double fj = (r - r0_) / dr_;
      const int b0 = std::clamp(static_cast<int>(std::floor(fb)), 0, beams_ - 2);
      const int j0 = std::clamp(static_cast<int>(std::floor(fj)), 0, samples_ - 2);
      PixelTap t;
      t.pixel = static_cast<std::uint32_t>(y * w_ + x);
      t.offset = static_cast<std::uint32_t>(b0 * samples_ + j0);
      t.wb = static_cast<float>(std::clamp(fb - b0, 0.0, 1.0));
      t.wr = static_cast<float>(std::clamp(fj - j0, 0.0, 1.0));
      taps_v.push_back(t);
    }
  // In A-line order, so the pixel pass streams through the A-lines (the frame it writes at
  // random fits in the L2 cache; the A-lines do not).
  std::sort(taps_v.begin(), taps_v.end(),
            [](const PixelTap& a, const PixelTap& b) { return a.offset < b.offset; });
  tap_count_ = taps_v.size();
  taps_.reset(new PixelTap[tap_count_]);
  std::copy(taps_v.begin(), taps_v.end(), taps_.get());

  overlay_.reset(new std::uint8_t[static_cast<std::size_t>(w_) * h_]);
  if (rc_.overlays)
    draw_scanner_overlay(fan, mean_mpp * 1e3, overlay_.get());  // ticks per displayed cm
  else
    std::memset(overlay_.get(), 0, static_cast<std::size_t>(w_) * h_);

  // Speckle: Rayleigh amplitude of unit mean (fully developed speckle, Goodman); noise: N(0,1).
  double mean = 0;
  for (int i = 0; i < 4096; ++i) {
    const double u = (i + 0.5) / 4096.0;
    speckle_lut_[i] = static_cast<float>(std::sqrt(-2.0 * std::log(1.0 - u)));
    mean += speckle_lut_[i] / 4096.0;
    gauss_lut_[i] = static_cast<float>(sim_random::normal_quantile(u));
  }
  for (float& s : speckle_lut_) s = static_cast<float>(s / mean);
  // Log compression: amplitude 1 -> 255, -dynamic_range dB -> 0.
  for (int i = 0; i < kCompressSize; ++i) {
    const double a = static_cast<double>(i) / (kCompressSize - 1);
    const double g = a > 0 ? 255.0 * (1.0 + 20.0 * std::log10(a) / rc_.dynamic_range_db) : 0.0;
    compress_lut_[i] = static_cast<std::uint8_t>(std::clamp(std::lround(g), 0L, 255L));
  }

  // The water column: its particles are placed in the fan through the inverse of the rays'
  // own mapping (probe metres -> in-plane pixel offsets from the apex).
  if (c.water.enabled()) {
    water_ = std::make_unique<WaterColumn>(c.water, c.scene, sim_->scene().objects_box(), c.seed,
                                           rc_.speed_of_sound_mps / (rc_.frequency_mhz * 1e6));
    water_echoes_.reset(new WaterEcho[WaterColumn::kMaxParticles]);
    Eigen::Matrix<double, 3, 2> A;
    A.col(0) = L.col(0);
    A.col(1) = L.col(1);
    probe_to_px_ = (A.transpose() * A).inverse() * A.transpose();
    apex_p_ = image_to_probe * Eigen::Vector3d(fan.origin_x_px, fan.origin_y_px, 0);
    normal_p_ = normal;
    const double mid = 0.5 * (fan.angle_min_rad + fan.angle_max_rad);
    centre_dir_p_ = (L * Eigen::Vector3d(std::sin(mid), std::cos(mid), 0)).normalized();
    angle_min_ = fan.angle_min_rad;
    angle_max_ = fan.angle_max_rad;
    sigma_e_ = rc_.slice_thickness_m / 2.3548;
    for (int b = 0; b < beams_; ++b) {
      half_angle_m_ =
          std::max(half_angle_m_, std::acos(std::clamp(dir_p_[b].dot(centre_dir_p_), -1.0, 1.0)));
      range_m_ = std::max(range_m_, (r0_ + (r_stop_ - r0_) / depth_scale_) * m_per_px_[b]);
    }
  }
}

FanRenderer::~FanRenderer() = default;

double FanRenderer::surface_amplitude(SurfaceKind kind, double c) const noexcept {
  c = std::clamp(c, 0.0, 1.0);
  switch (kind) {
    case SurfaceKind::kBed:
      return refl_gravel_ *
             (rc_.gravel_specular * std::pow(c, rc_.gravel_specular_exp) + rc_.gravel_diffuse * c);
    case SurfaceKind::kWall:
      return refl_wall_ *
             (rc_.object_specular * std::pow(c, rc_.object_specular_exp) + rc_.object_diffuse * c);
    case SurfaceKind::kObject:
      return refl_object_ *
             (rc_.object_specular * std::pow(c, rc_.object_specular_exp) + rc_.object_diffuse * c);
    case SurfaceKind::kNone:
    case SurfaceKind::kParticle:  // the water column's echoes are drawn elsewhere
    case SurfaceKind::kBubble:
    case SurfaceKind::kFish:
      break;
  }
  return 0.0;
}

double FanRenderer::specular_reflectivity(SurfaceKind kind) const noexcept {
  switch (kind) {
    case SurfaceKind::kBed:
      return refl_gravel_ * rc_.gravel_specular;
    case SurfaceKind::kWall:
      return refl_wall_ * rc_.object_specular;
    case SurfaceKind::kObject:
      return refl_object_ * rc_.object_specular;
    case SurfaceKind::kNone:
    case SurfaceKind::kParticle:  // the water column's echoes are drawn elsewhere
    case SurfaceKind::kBubble:
    case SurfaceKind::kFish:
      break;
  }
  return 0.0;
}

void FanRenderer::truth_image(std::uint8_t* labels, std::uint8_t* objects) const noexcept {
  const std::size_t n = static_cast<std::size_t>(w_) * h_;
  if (labels) std::memset(labels, kNoEcho, n);
  if (objects) std::memset(objects, kNoEcho, n);
  const double half = 3.0 * axial_sigma_px_;
  const std::size_t S = static_cast<std::size_t>(samples_);
  for (std::size_t i = 0; i < tap_count_; ++i) {
    const PixelTap& t = taps_[i];
    // The nearer of the tap's two beams, and the pixel's radius.
    const std::size_t b = t.offset / S + (t.wb >= 0.5f ? 1 : 0);
    const double r = r0_ + (static_cast<double>(t.offset % S) + t.wr) * dr_;
    const BeamTruth& tb = truth_[std::min(b, static_cast<std::size_t>(beams_ - 1))];
    if (tb.range_px <= 0 || std::fabs(r - tb.range_px) > half) continue;
    if (labels) labels[t.pixel] = tb.label;
    if (objects) objects[t.pixel] = tb.object;
  }
}

void FanRenderer::splat(float* line, double j, double amp) const noexcept {
  const double fl = std::floor(j);
  int p = static_cast<int>(std::lround((j - fl) * kPhases));
  int base = static_cast<int>(fl) - kernel_half_;
  if (p == kPhases) {
    p = 0;
    ++base;
  }
  const int taps = 2 * kernel_half_ + 1;
  const float* k = kernel_.get() + p * taps;
  const int m0 = std::max(0, -base), m1 = std::min(taps, samples_ - base);
  const float a = static_cast<float>(amp);
  for (int m = m0; m < m1; ++m) line[base + m] += a * k[m];
}

void FanRenderer::splat_tail(float* line, double j, double amp) const noexcept {
  // Scatter from inside the gravel: exp(-x / tail) after the surface, with a smooth onset over
  // the axial PSF so the surface echo's peak stays at the surface.
  int s = static_cast<int>(std::ceil(j));
  double v = amp * std::pow(tail_decay_, s - j), rise = std::pow(tail_rise_, s - j);
  for (; s < samples_ && v > 1e-4; ++s) {  // 1e-4: 30 dB under the display floor
    line[s] += static_cast<float>(v * (1.0 - rise));
    v *= tail_decay_;
    rise *= tail_rise_;
  }
}

void FanRenderer::cast_rays(const Eigen::Isometry3d& T, bool with_removed) noexcept {
  const Scene& scene = sim_->scene();
  const Eigen::Matrix3d R = T.linear();
  const double shadow = rc_.shadow;
  // Per beam: cast the elevation rays first, then write the A-line once (background with the
  // shadow cuts), then add the echoes. Fixed-size scratch: no allocation.
  // Elevation rays x (hit, bed, bed tail, reverbs, water body), plus the central ray's
  // multipath echo.
  constexpr int kMaxEchoes = 9 * (3 + 4 + 1) + 1;
  const int mid = elev_ / 2;  // the central ray (offset 0 for an odd count)
  Echo echoes[kMaxEchoes];
  double cut_j[9], cut_w[9];
  const bool water_bodies = water_ && water_->body_count() > 0;
  for (int b = 0; b < beams_; ++b) {
    float* line = aline_.get() + static_cast<std::size_t>(b) * samples_;
    const Eigen::Vector3d ob = T * origin_p_[b];
    const Eigen::Vector3d d = R * dir_p_[b];
    const double mpp = m_per_px_[b];
    const double t0 = r0_ * mpp, t1 = t0 + (r_stop_ - r0_) * mpp / depth_scale_;
    const double to_sample = depth_scale_ / (mpp * dr_);  // metres along the ray -> samples
    int n_echo = 0, n_cut = 0;
    auto att = [&](double j) {
      return attenuation_[std::clamp(static_cast<int>(std::lround(j)), 0, samples_ - 1)];
    };
    BeamTruth& tb = truth_[b];
    tb = BeamTruth{};
    double body_j = -1, body_amp = 0;  // the central ray's bubble or fish, if any
    SurfaceKind body_kind = SurfaceKind::kNone;
    Eigen::Vector3d body_point = Eigen::Vector3d::Zero();
    for (int k = 0; k < elev_; ++k) {
      const double w = elev_weight_[k];
      RayCast rc;
      const Eigen::Vector3d o = ob + R * elev_offset_p_[k];
      scene.cast(o, d, t0, t1, &rc, with_removed);
      // A bubble or fish in front of the surface: its echo, and the ray's later echoes pass it.
      WaterHit wh;
      const bool body = water_bodies && water_->hit(o, d, t0, rc.first.hit ? rc.first.t : t1, &wh);
      if (body) {
        const double jw = (wh.t - t0) * to_sample;
        const double aw = wh.reflectivity * WaterColumn::lobe(wh.kind, std::fabs(wh.normal.dot(d)));
        echoes[n_echo++] = {jw, w * aw * att(jw), false};
        if (k == mid) {
          body_j = jw;
          body_amp = aw * att(jw);
          body_kind = wh.kind;
          body_point = o + wh.t * d;
        }
      }
      const int ray_first = n_echo;
      if (!rc.first.hit) continue;
      const double j = (rc.first.t - t0) * to_sample;
      const double a0 = surface_amplitude(rc.first.kind, std::fabs(rc.first.normal.dot(d)));
      echoes[n_echo++] = {j, w * a0 * att(j), false};
      if (k == mid) {
        const Eigen::Vector3d p = o + rc.first.t * d;
        tb.range_px = static_cast<float>(r0_ + j * dr_);
        tb.amplitude = static_cast<float>(a0 * att(j));
        tb.kind = static_cast<std::uint8_t>(rc.first.kind);
        tb.label = rc.first.label;
        tb.object = rc.first.object;
        tb.point = p.cast<float>();
        if (rc_.multipath_gain > 0) {
          // Mirror path: on along the specular reflection, back the same way.
          const Eigen::Vector3d n = rc.first.normal.dot(d) < 0 ? rc.first.normal : -rc.first.normal;
          const Eigen::Vector3d r = d - 2.0 * d.dot(n) * n;
          const double spec = specular_reflectivity(rc.first.kind);
          RayCast mp;
          if (spec > 0 && t1 > rc.first.t)
            scene.cast(p + 1e-6 * n, r, 0.0, t1 - rc.first.t, &mp, with_removed);
          if (mp.first.hit) {
            const double jm = (rc.first.t + 1e-6 + mp.first.t - t0) * to_sample;
            const double am = rc_.multipath_gain * spec * spec *
                              surface_amplitude(mp.first.kind, std::fabs(mp.first.normal.dot(r))) *
                              att(jm);
            if (jm < samples_ - 1) {
              // The central ray stands for the whole slice here: full weight, not w.
              echoes[n_echo++] = {jm, am, false};
              tb.multipath_range_px = static_cast<float>(r0_ + jm * dr_);
              tb.multipath_amplitude = static_cast<float>(am);
            }
          }
        }
      }
      // No talc inside a solid: behind the hit only the shadowed share of the scatter remains.
      cut_j[n_cut] = j;
      cut_w[n_cut++] = w * (1.0 - shadow);
      if (rc.first.kind == SurfaceKind::kBed) {
        echoes[n_echo++] = {j, w * a0 * att(j) * rc_.gravel_tail_amp, true};
      } else if (rc.bed_behind.hit) {
        const double jb = (rc.bed_behind.t - t0) * to_sample;
        const double ab =
            w * shadow *
            surface_amplitude(SurfaceKind::kBed, std::fabs(rc.bed_behind.normal.dot(d))) * att(jb);
        echoes[n_echo++] = {jb, ab, false};
        echoes[n_echo++] = {jb, ab * rc_.gravel_tail_amp, true};
      }
      // Reverberation: the echo bounces between face and reflector, m round trips.
      double am = a0;
      for (int m = 2; m <= rc_.reverb_count + 1; ++m) {
        am *= rc_.reverb_coeff * a0;
        const double jm = m * j;
        if (jm >= samples_ - 1) break;
        echoes[n_echo++] = {jm, w * am * att(jm), false};
      }
      if (body)
        for (int e = ray_first; e < n_echo; ++e) echoes[e].amp *= wh.transmission;
    }
    if (body_j >= 0) {
      tb.behind_range_px = tb.range_px;
      tb.range_px = static_cast<float>(r0_ + body_j * dr_);
      tb.amplitude = static_cast<float>(body_amp);
      tb.kind = static_cast<std::uint8_t>(body_kind);
      tb.label = body_kind == SurfaceKind::kBubble ? kLabelBubble : kLabelFish;
      tb.object = kObjectWater;
      tb.point = body_point.cast<float>();
    }
    const double hide_j = n_water_ > 0 ? particles_before(b, echoes, n_echo) : 0.0;
    // Background, cut step by step at each (sorted) hit.
    for (int i = 1; i < n_cut; ++i)
      for (int m = i; m > 0 && cut_j[m] < cut_j[m - 1]; --m) {
        std::swap(cut_j[m], cut_j[m - 1]);
        std::swap(cut_w[m], cut_w[m - 1]);
      }
    int s = 0;
    float cut = 0;
    for (int c = 0; c <= n_cut; ++c) {
      const int end =
          c < n_cut ? std::clamp(static_cast<int>(std::ceil(cut_j[c])), 0, samples_) : samples_;
      for (; s < end; ++s) line[s] = background_[s] - cut * scatter_[s];
      if (c < n_cut) cut += static_cast<float>(cut_w[c]);
    }
    for (int e = 0; e < n_echo; ++e) {
      if (echoes[e].tail)
        splat_tail(line, echoes[e].j, echoes[e].amp);
      else
        splat(line, echoes[e].j, echoes[e].amp);
    }
    if (n_water_ > 0) particles_splat(b, line, hide_j);
  }
}

void FanRenderer::prepare_water(const Eigen::Isometry3d& T, std::uint64_t k) noexcept {
  n_water_ = 0;
  water_lo_ = 0;
  WaterSlice s;
  s.apex = T * apex_p_;
  s.normal = T.linear() * normal_p_;
  s.centre_dir = T.linear() * centre_dir_p_;
  s.half_angle_rad = half_angle_m_ + 0.02;
  s.range_m = range_m_;
  s.particle_reach_m = 3.5 * sigma_e_;  // the elevation profile is down 44 dB there
  s.body_reach_m = 0.5 * rc_.slice_thickness_m;
  water_->prepare(seconds_from_ns(sim_->frame_time_ns(k)), s);
  const Eigen::Isometry3d to_probe = T.inverse();
  // The lateral blur spreads a splat on one beam over 2h + 1 with a peak of 1 / (2h + 1): the
  // splat is scaled back so the particle's echo peaks at its amplitude.
  const double blur_gain = 2 * blur_half_ + 1;
  const double span = angle_max_ - angle_min_;
  for (int i = 0; i < water_->particle_count(); ++i) {
    const WaterParticle& p = water_->particles()[i];
    const Eigen::Vector3d rel = to_probe * p.point - apex_p_;
    const double e = rel.dot(normal_p_);
    const double we = sigma_e_ > 0 ? std::exp(-0.5 * e * e / (sigma_e_ * sigma_e_))
                                   : (std::fabs(e) <= 0.5 * p.diameter_m ? 1.0 : 0.0);
    if (we < 1e-3) continue;
    const Eigen::Vector2d px = probe_to_px_ * (rel - e * normal_p_);  // pixels from the apex
    const double a = std::atan2(px.x(), px.y());
    if (a < angle_min_ || a > angle_max_) continue;
    const double j = (px.norm() - r0_) * depth_scale_ / dr_;
    if (!(j >= 0 && j <= samples_ - 2)) continue;
    const double amp = p.amplitude * we * attenuation_[static_cast<int>(std::lround(j))];
    WaterEcho& w = water_echoes_[n_water_++];
    w.beam = static_cast<float>((a - angle_min_) / span * (beams_ - 1));
    w.j = static_cast<float>(j);
    w.range_px = static_cast<float>(r0_ + j * dr_);
    w.amplitude = static_cast<float>(amp);
    w.splat = static_cast<float>(amp * blur_gain);
    w.elevation_m = static_cast<float>(e);
    w.elevation_weight = static_cast<float>(we);
    w.in_front = false;
    w.point = p.point.cast<float>();
  }
  std::sort(water_echoes_.get(), water_echoes_.get() + n_water_,
            [](const WaterEcho& x, const WaterEcho& y) { return x.beam < y.beam; });
}

double FanRenderer::particles_before(int b, Echo* echoes, int n_echo) noexcept {
  BeamTruth& tb = truth_[b];
  const double hide_j =
      tb.range_px > 0 ? (tb.range_px - r0_) / dr_ : std::numeric_limits<double>::infinity();
  const double reach = blur_half_ + 1.0;
  while (water_lo_ < n_water_ && water_echoes_[water_lo_].beam < b - reach) ++water_lo_;
  const double keep_share = water_->config().particle_shadow;
  const double half_fwhm = blur_half_ + 0.5;  // the lateral FWHM is about 2h + 1 beams
  double truth_j = hide_j;
  for (int i = water_lo_; i < n_water_ && water_echoes_[i].beam <= b + reach; ++i) {
    WaterEcho& we = water_echoes_[i];
    if (we.j >= hide_j) continue;
    const double off = std::fabs(we.beam - b);
    if (off <= 0.5) we.in_front = true;
    if (off > half_fwhm) continue;
    // The sound the particle intercepts (its elevation weight's share of the loss) is missing
    // from everything behind it on the beams it lies on.
    if (keep_share < 1) {
      const double keep = 1.0 - (1.0 - keep_share) * we.elevation_weight;
      for (int e = 0; e < n_echo; ++e)
        if (echoes[e].j > we.j) echoes[e].amp *= keep;
    }
    if (we.elevation_weight >= 0.5 && we.j < truth_j) {
      truth_j = we.j;
      if (tb.kind < static_cast<std::uint8_t>(SurfaceKind::kParticle))
        tb.behind_range_px = tb.range_px;
      tb.range_px = we.range_px;
      tb.amplitude = we.amplitude;
      tb.kind = static_cast<std::uint8_t>(SurfaceKind::kParticle);
      tb.label = kLabelParticle;
      tb.object = kObjectWater;
      tb.point = we.point;
    }
  }
  return hide_j;
}

void FanRenderer::particles_splat(int b, float* line, double hide_j) const noexcept {
  for (int i = water_lo_; i < n_water_ && water_echoes_[i].beam <= b + 1; ++i) {
    const WaterEcho& we = water_echoes_[i];
    if (we.j >= hide_j) continue;
    const int b0 = static_cast<int>(std::floor(we.beam));
    const double f = we.beam - b0;
    const double share = b0 == b ? 1.0 - f : (b0 + 1 == b ? f : 0.0);
    if (share > 0) splat(line, we.j, we.splat * share);
  }
}

namespace {
// Row kernels of the blur. n is a multiple of 8 (samples_ is padded): the fixed 8-wide inner
// loops let GCC vectorise at -O2, whose cost model refuses loops that need a scalar epilogue.
void add_row(double* __restrict acc, const float* __restrict r, int n) noexcept {
  for (int s = 0; s < n; s += 8)
    for (int k = 0; k < 8; ++k) acc[s + k] += r[s + k];
}
void slide_row(double* __restrict acc, const float* __restrict add, const float* __restrict sub,
               int n) noexcept {
  for (int s = 0; s < n; s += 8)
    for (int k = 0; k < 8; ++k) acc[s + k] += static_cast<double>(add[s + k]) - sub[s + k];
}
void scale_row(const double* __restrict acc, float* __restrict out, double inv, int n) noexcept {
  for (int s = 0; s < n; s += 8)
    for (int k = 0; k < 8; ++k) out[s + k] = static_cast<float>(acc[s + k] * inv);
}
}  // namespace

void FanRenderer::blur_beams() noexcept {
  // Two box passes of width 2h+1 across beams (edges clamped), fused in one sweep over the
  // A-lines: pass 1 keeps its rows in a ring of 2h+2 A-lines, pass 2 runs h rows behind it and
  // writes back in place; the originals it overwrites were copied into a second ring first.
  // Both rings stay in cache, so the A-lines are read once and written once. Double running
  // sums: no drift over a thousand beams.
  if (blur_half_ <= 0) return;
  const int S = samples_, B = beams_, hw = blur_half_, ring = 2 * hw + 2;
  const double inv = 1.0 / (2 * hw + 1);
  float* al = aline_.get();
  float* src_ring = scratch_.get();
  float* p1_ring = scratch_.get() + static_cast<std::size_t>(ring) * S;
  double* acc1 = acc_.get();
  double* acc2 = acc_.get() + S;
  auto clampb = [B](int i) { return std::clamp(i, 0, B - 1); };
  auto src = [&](int i) { return src_ring + static_cast<std::size_t>(clampb(i) % ring) * S; };
  auto p1 = [&](int i) { return p1_ring + static_cast<std::size_t>(clampb(i) % ring) * S; };
  int loaded = -1;
  auto load_upto = [&](int i) {
    for (i = clampb(i); loaded < i;) {
      ++loaded;
      std::memcpy(src_ring + static_cast<std::size_t>(loaded % ring) * S,
                  al + static_cast<std::size_t>(loaded) * S, sizeof(float) * S);
    }
  };
  auto pass2 = [&](int b) {  // needs pass-1 rows up to b + hw
    if (b == 0) {
      std::fill(acc2, acc2 + S, 0.0);
      for (int i = -hw; i <= hw; ++i) add_row(acc2, p1(i), S);
    } else {
      slide_row(acc2, p1(b + hw), p1(b - hw - 1), S);
    }
    scale_row(acc2, al + static_cast<std::size_t>(b) * S, inv, S);
  };
  for (int b = 0; b < B; ++b) {
    load_upto(b + hw);
    if (b == 0) {
      std::fill(acc1, acc1 + S, 0.0);
      for (int i = -hw; i <= hw; ++i) add_row(acc1, src(i), S);
    } else {
      slide_row(acc1, src(b + hw), src(b - hw - 1), S);
    }
    scale_row(acc1, p1(b), inv, S);
    if (b >= hw) pass2(b - hw);
  }
  for (int b = std::max(0, B - hw); b < B; ++b) pass2(b);
}

void FanRenderer::render(double t_s, std::uint64_t frame_index, std::uint8_t* dst) noexcept {
  const SimConfig& c = sim_->config();
  Eigen::Isometry3d flange_to_base = sim_->trajectory().flange_to_base(t_s);
  // A knocked bracket: the probe sits at flange * bracket * knock from then on, which is the
  // pose render_pose sees through the bracket when the flange is moved by bracket * knock *
  // bracket^-1.
  if (c.probe_knock_at_s >= 0 && t_s >= c.probe_knock_at_s)
    flange_to_base =
        flange_to_base * c.probe_to_flange * c.probe_knock * c.probe_to_flange.inverse();
  // A removed object is in the tank until its time (the truth is the scene without it).
  render_pose(flange_to_base, frame_index, dst, sim_->scene().removed_present(t_s));
}

void FanRenderer::render_pose(const Eigen::Isometry3d& flange_to_base, std::uint64_t frame_index,
                              std::uint8_t* dst, bool with_removed) noexcept {
  std::memcpy(dst, overlay_.get(), static_cast<std::size_t>(w_) * h_);
  const Eigen::Isometry3d probe_to_base = flange_to_base * sim_->config().probe_to_flange;
  if (water_) prepare_water(probe_to_base, frame_index);
  cast_rays(probe_to_base, with_removed);
  blur_beams();
  const float* al = aline_.get();
  const std::size_t S = static_cast<std::size_t>(samples_);
  const float scale = static_cast<float>(kCompressSize - 1);
  const PixelTap* taps = taps_.get();
  if (noise_) {
    const std::uint64_t key = sim_random::hash(seed_, sim_random::kSpeckle, frame_index);
    const float en = static_cast<float>(rc_.electronic_noise);
    for (std::size_t i = 0; i < tap_count_; ++i) {
      const PixelTap& t = taps[i];
      const float* p = al + t.offset;
      const float v0 = p[0] + t.wb * (p[S] - p[0]);
      const float v1 = p[1] + t.wb * (p[S + 1] - p[1]);
      float v = v0 + t.wr * (v1 - v0);
      const std::uint64_t h = sim_random::mix64(key + t.pixel);
      v = v * speckle_lut_[h & 4095] + en * gauss_lut_[(h >> 12) & 4095];
      const int idx = std::clamp(static_cast<int>(v * scale + 0.5f), 0, kCompressSize - 1);
      dst[t.pixel] = compress_lut_[idx];
    }
  } else {
    for (std::size_t i = 0; i < tap_count_; ++i) {
      const PixelTap& t = taps[i];
      const float* p = al + t.offset;
      const float v0 = p[0] + t.wb * (p[S] - p[0]);
      const float v1 = p[1] + t.wb * (p[S + 1] - p[1]);
      const float v = v0 + t.wr * (v1 - v0);
      const int idx = std::clamp(static_cast<int>(v * scale + 0.5f), 0, kCompressSize - 1);
      dst[t.pixel] = compress_lut_[idx];
    }
  }
}

}  // namespace echosight
