#pragma once
// FanRenderer: draws the 8-bit grey frame the scanner would show for the probe pose at time t.
//
// Model (docs/simulator.md has the details and where each value comes from):
//  1. Rays: render_beams beams across the fan, each cast as elevation_rays parallel rays across
//     the slice thickness. A beam's ray starts at the fan apex pixel and runs along the beam's
//     pixel direction, both mapped through ImageToProbe, ProbeToFlange and FlangeToBase(t): the
//     exact inverse of the back-projector, so a noise-free echo lands where it reconstructs.
//  2. A-lines (echo amplitude vs range, per beam): the first hit's echo (specular cos^n +
//     diffuse cos of the incidence angle, per material) as an axial Gaussian PSF centred at the
//     true range; reverberations at 2x, 3x the depth from the probe face; the bed behind an
//     object, shadowed; the scatter tail inside the gravel; talc volume scatter (shadowed behind
//     the first hit), near-field ring-down, depth attenuation.
//     Echo strengths per material from the *_reflectivity values or (impedance_model) from the
//     impedance mismatch; attenuation in dB/cm/MHz (water ~ f^2, talc ~ f) less the TGC; on the
//     central ray, multipath: the specular bounce off the first surface and what it hits.
//  3. Lateral beam width: a two-pass box blur across beams (a triangle of the configured FWHM).
//  4. Pixels: each fan pixel's (range, angle) was mapped at construction to a bilinear tap into
//     the A-lines; with noise on, the value is multiplied by fully developed speckle (Rayleigh,
//     unit mean) and gets additive electronic noise, both drawn from a counter-based hash of
//     (seed, frame index, pixel); then log compression to 0..255. Outside the fan: the static
//     scanner overlay (scanner_overlay.h), black elsewhere.
//  5. The water column (water_column.h, off by default): particles within reach of the slice
//     are point echoes (the axial PSF at their range, the lateral blur across beams, the
//     elevation profile's weight) in front of the beam's first surface, which still shows behind
//     them (a particle shadows nearly nothing); bubbles and fish are bodies the rays enter: an
//     echo at the entry, the ray's later echoes times the body's transmission.
//
// Ground truth of the last frame: per beam, the first echo of its central ray (range, surface
// kind, part label, object id, base-frame point), and truth_image(): per fan pixel, the label /
// object of the echo it shows (within 3 axial sigma of a beam's first echo), kNoEcho elsewhere.
// A beam whose first echo is a particle, bubble or fish says so (kind kParticle / kBubble /
// kFish, object kObjectWater) and where the surface behind it lies; water_echoes() lists the
// frame's particle echoes.
//
// Contract: construction allocates every buffer (and may throw std::invalid_argument); render()
// allocates nothing, is noexcept, and is called by one thread at a time (it owns its scratch).
// Output depends only on (config, t, frame index): same seed, same bytes.
#include <Eigen/Geometry>
#include <cstdint>
#include <memory>
#include <vector>

#include "pipeline/sim/simulation.h"
#include "pipeline/sim/water_column.h"

namespace echosight {

// The fan and ImageToProbe of the scanner's own display when the grabbed frame (`f`,
// `image_to_probe`) is that display resampled by 1 / s (SimGrabConfig::scanner_scale).
FanGeometry scaled_fan(const FanGeometry& f, double s);
Eigen::Affine3d scaled_image_to_probe(const Eigen::Affine3d& image_to_probe, double s);

class FanRenderer {
 public:
  // display_scale (in [1, 4]): render the scanner's display at that many pixels per grabbed
  // pixel (scaled_fan / scaled_image_to_probe of the config's rig): width(), height(), the
  // truth and the overlay are then in display pixels (screen_grab.h resamples them).
  explicit FanRenderer(std::shared_ptr<const Simulation> sim, double display_scale = 1.0);
  ~FanRenderer();

  // Renders the scene at scan time t_s (the probe at Trajectory::flange_to_base(t_s)) into dst
  // (width() * height() bytes). frame_index keys the speckle and noise draws and the water
  // column (its members are where they are at the frame's time, Simulation::frame_time_ns).
  // A removed object (SimSceneConfig::remove) is drawn while t_s < remove_at_s.
  void render(double t_s, std::uint64_t frame_index, std::uint8_t* dst) noexcept;
  // The same for an explicit pose (tests, tools); with_removed: a removed object is drawn (the
  // scene at the start of the scan), else the scene at its end.
  void render_pose(const Eigen::Isometry3d& flange_to_base, std::uint64_t frame_index,
                   std::uint8_t* dst, bool with_removed = true) noexcept;

  int width() const { return w_; }
  int height() const { return h_; }
  int beams() const { return beams_; }
  int samples() const { return samples_; }  // A-line samples per beam
  // The last frame's A-lines after the lateral blur (beams() x samples(), linear amplitude)
  // and the pixel radius of sample j.
  const float* alines() const { return aline_.get(); }
  double sample_radius_px(double j) const { return r0_ + j * dr_; }
  const std::uint8_t* overlay() const { return overlay_.get(); }

  struct BeamTruth {
    float range_px = 0;            // pixel radius of the first echo (central ray); 0: none
    float amplitude = 0;           // its echo amplitude (linear, before blur and speckle)
    std::uint8_t kind = 0;         // SurfaceKind
    std::uint8_t label = 0;        // PartLabel
    std::uint8_t object = 0;       // object id (scene.h)
    float multipath_range_px = 0;  // pixel radius of the multipath echo; 0: none
    float multipath_amplitude = 0;
    Eigen::Vector3f point = Eigen::Vector3f::Zero();  // the first hit, base frame, metres
    // kind kParticle / kBubble / kFish: the pixel radius of the surface behind it; 0: none.
    float behind_range_px = 0;
  };
  static constexpr std::uint8_t kNoEcho = 255;
  // beams() entries for the last rendered frame.
  const BeamTruth* beam_truth() const { return truth_.get(); }
  // width() x height() label and / or object images of the last frame (either may be null).
  void truth_image(std::uint8_t* labels, std::uint8_t* objects) const noexcept;

  // The last frame's particle echoes (within reach of the slice and inside the fan).
  struct WaterEcho {
    float beam = 0;              // fractional beam index (0 .. beams() - 1)
    float range_px = 0;          // pixel radius (as the scanner shows it)
    float amplitude = 0;         // peak echo (linear, elevation weight and attenuation included)
    float elevation_m = 0;       // offset from the slice's centre plane
    float elevation_weight = 0;  // the elevation profile there (1 in the centre, 0.5 at FWHM/2)
    bool in_front = false;       // in front of the first surface (or body) on its nearest beam
    Eigen::Vector3f point = Eigen::Vector3f::Zero();  // base frame, metres
    float j = 0, splat = 0;  // A-line sample and the amplitude splatted (before the blur)
  };
  int water_echo_count() const { return n_water_; }
  const WaterEcho* water_echoes() const { return water_echoes_.get(); }
  const WaterColumn* water() const { return water_.get(); }

 private:
  struct PixelTap {
    std::uint32_t pixel;   // offset in the frame
    std::uint32_t offset;  // A-line element of the (beam, sample) corner
    float wb, wr;          // weights of beam + 1, sample + 1
  };
  void cast_rays(const Eigen::Isometry3d& probe_to_base, bool with_removed) noexcept;
  void prepare_water(const Eigen::Isometry3d& probe_to_base, std::uint64_t frame_index) noexcept;
  struct Echo {
    double j, amp;  // A-line sample, amplitude
    bool tail;      // the gravel's scatter tail (splat_tail) rather than a PSF
  };
  // The particles near beam b, before its A-line is written: their shadow on the beam's echoes
  // and the beam's truth; returns the sample beyond which they are hidden (the first surface or
  // body). After: their splats.
  double particles_before(int b, Echo* echoes, int n_echo) noexcept;
  void particles_splat(int b, float* line, double hide_j) const noexcept;
  void splat(float* line, double j, double amp) const noexcept;
  void splat_tail(float* line, double j, double amp) const noexcept;
  void blur_beams() noexcept;
  double surface_amplitude(SurfaceKind kind, double cos_inc) const noexcept;
  double specular_reflectivity(SurfaceKind kind) const noexcept;

  std::shared_ptr<const Simulation> sim_;
  const SimRenderConfig& rc_;
  int w_ = 0, h_ = 0;
  int beams_ = 0, samples_ = 0, elev_ = 0;
  double r0_ = 0, dr_ = 0, r_stop_ = 0;
  double depth_scale_ = 1;  // scanner / water speed of sound
  int blur_half_ = 0;       // box half-width, beams
  int kernel_half_ = 0;     // Gaussian taps each side
  static constexpr int kPhases = 32;
  bool noise_ = true;
  std::uint64_t seed_ = 0;

  // Per beam, probe frame: ray origin at the apex, unit direction, metres per pixel of range.
  std::vector<Eigen::Vector3d> origin_p_, dir_p_;
  std::vector<double> m_per_px_;
  std::vector<Eigen::Vector3d> elev_offset_p_;  // per elevation ray
  std::vector<double> elev_weight_;

  std::unique_ptr<float[]> aline_;        // beams x samples
  std::unique_ptr<float[]> scratch_;      // the blur's two rings of A-lines
  std::unique_ptr<double[]> acc_;         // 2 x samples: running sums of the blur
  std::unique_ptr<float[]> background_;   // samples: volume scatter + ring-down
  std::unique_ptr<float[]> scatter_;      // samples: the volume scatter alone
  std::unique_ptr<float[]> attenuation_;  // samples
  std::unique_ptr<float[]> kernel_;       // kPhases x (2 * kernel_half + 1)
  double tail_decay_ = 0;                 // per sample, gravel scatter tail
  double tail_rise_ = 0;                  // per sample, its onset
  std::unique_ptr<BeamTruth[]> truth_;
  double refl_object_ = 1, refl_gravel_ = 1, refl_wall_ = 1;  // per-material reflectivity
  double axial_sigma_px_ = 1;
  std::unique_ptr<PixelTap[]> taps_;
  std::size_t tap_count_ = 0;
  std::unique_ptr<std::uint8_t[]> overlay_;  // the frame outside the fan

  // The water column (null when off) and the geometry to place its particles in the fan.
  std::unique_ptr<WaterColumn> water_;
  std::unique_ptr<WaterEcho[]> water_echoes_;  // WaterColumn::kMaxParticles
  int n_water_ = 0, water_lo_ = 0;
  Eigen::Matrix<double, 2, 3> probe_to_px_ = Eigen::Matrix<double, 2, 3>::Zero();  // in-plane
  Eigen::Vector3d apex_p_ = Eigen::Vector3d::Zero(), normal_p_ = Eigen::Vector3d::UnitY();
  Eigen::Vector3d centre_dir_p_ = Eigen::Vector3d::UnitZ();
  double angle_min_ = 0, angle_max_ = 0, half_angle_m_ = 0, range_m_ = 0, sigma_e_ = 0;
  float speckle_lut_[4096];
  float gauss_lut_[4096];
  static constexpr int kCompressSize = 16384;
  std::uint8_t compress_lut_[kCompressSize];
};

}  // namespace echosight
