#pragma once
// WaterColumn: what floats in the tank's water (SimWaterConfig, docs/simulator.md "Water
// column"): suspended particles, rising gas bubbles and fish. For each frame it tells the fan
// renderer which of them lie within reach of the elevation slice, from (seed, scan time) alone:
// no state is carried from frame to frame, so any frame renders the same on any thread.
//
// Populations (particles, bubbles): an unbounded lattice of cells in a frame that moves with
// the population's common velocity (the current; for bubbles also the rise); each cell holds a
// fixed number of slots (density x cell volume, the fraction drawn per cell). A slot holds one
// member at a time: it lives particle_lifetime_s (phases staggered per slot), then the slot's
// next member appears at a fresh place in the cell; while it lives it moves with its own drift
// velocity on top of the common one. Bubbles live for ever: they come up out of the gravel
// (hidden under it until then) and leave at the water line. Only cells near the slice are
// visited, so the work per frame scales with the slice's volume, not the tank's. Members
// outside the tank's water (x, y within the walls, z between the floor and the water line)
// are left out; those under the gravel or inside an object are hidden by the renderer (they lie
// behind the beam's first surface).
// Fish: ellipsoids swimming horizontal circles round the objects' box centre.
//
// Particles are point scatterers (drawn by the renderer as its PSF); bubbles and fish are
// bodies the renderer's rays enter (hit()).
//
// Contract: built once (allocates fixed-capacity lists); prepare() and hit() are noexcept and
// allocation-free; prepare() writes the frame's lists, so one thread at a time (the renderer's).
#include <Eigen/Geometry>
#include <cstdint>
#include <memory>

#include "pipeline/sim/scene.h"
#include "pipeline/sim/sim_config.h"

namespace echosight {

// Truth ids of the water column's echoes: part labels (user meshes take theirs from files, so
// these are only unlikely to collide) and one object id above the meshes' (at most 3 + 249).
inline constexpr std::uint8_t kLabelParticle = 250, kLabelBubble = 251, kLabelFish = 252;
inline constexpr std::uint8_t kObjectWater = 253;

// The frame's elevation slice and fan, base frame.
struct WaterSlice {
  Eigen::Vector3d apex = Eigen::Vector3d::Zero();          // the fan apex
  Eigen::Vector3d normal = Eigen::Vector3d::UnitY();       // unit normal of the image plane
  Eigen::Vector3d centre_dir = -Eigen::Vector3d::UnitZ();  // unit, the central beam
  double half_angle_rad = 0.84;                            // half the fan's opening
  double range_m = 0.12;                                   // farthest range from the apex
  double particle_reach_m = 2e-3;                          // particles: |elevation| up to this
  double body_reach_m = 1e-3;  // bodies: the rays' elevation offsets reach this far
};

// A particle within reach of the slice.
struct WaterParticle {
  Eigen::Vector3d point = Eigen::Vector3d::Zero();  // base frame, metres
  double amplitude = 0;  // reflectivity x size factor (linear, in the slice centre, no loss)
  double diameter_m = 0;
};

// A ray's entry into a bubble or a fish.
struct WaterHit {
  double t = 0;                                       // along the ray, metres
  Eigen::Vector3d normal = Eigen::Vector3d::UnitZ();  // unit, outward
  SurfaceKind kind = SurfaceKind::kNone;              // kBubble or kFish
  double reflectivity = 0;
  double transmission = 1;  // amplitude share that goes on past the body
};

class WaterColumn {
 public:
  // wavelength_m: in water at the probe's centre frequency (the particles' scattering law).
  WaterColumn(const SimWaterConfig& cfg, const SimSceneConfig& scene,
              const Eigen::AlignedBox3d& objects_box, std::uint64_t seed, double wavelength_m);
  ~WaterColumn();

  bool enabled() const { return cfg_.enabled(); }
  const SimWaterConfig& config() const { return cfg_; }

  // The members within reach of the slice at scan time t_s.
  void prepare(double t_s, const WaterSlice& slice) noexcept;
  int particle_count() const { return n_particles_; }
  const WaterParticle* particles() const { return particles_.get(); }
  int body_count() const { return n_bodies_; }
  SurfaceKind body_kind(int i) const { return bodies_[i].kind; }
  const Eigen::Vector3d& body_centre(int i) const { return bodies_[i].centre; }  // base frame
  // Members beyond the lists' capacities in the last frame (left out).
  std::uint64_t overflow() const { return overflow_; }

  // The nearest body that the ray o + t d (d unit) enters within [t_min, t_max); false: none.
  bool hit(const Eigen::Vector3d& o, const Eigen::Vector3d& d, double t_min, double t_max,
           WaterHit* out) const noexcept;
  // Echo strength of a body per unit reflectivity at incidence cosine c: bubbles reflect
  // mostly specularly (the PLA lobe), fish diffusely (the gravel's).
  static double lobe(SurfaceKind kind, double c) noexcept;

  static constexpr int kMaxParticles = 4096;
  static constexpr int kMaxBodies = 64;

  // One population's lattice (public for the tests' expectations; see the top of the file).
  struct Population {
    SurfaceKind kind = SurfaceKind::kParticle;
    std::uint64_t key = 0;                               // hash of (seed, stream)
    double cell_m = 0.01;                                // lattice cell edge
    double per_cell = 0;                                 // mean members per cell
    Eigen::Vector3d velocity = Eigen::Vector3d::Zero();  // the common velocity, m/s
    double lifetime_s = 0;                               // 0: for ever
    double drift_sigma_mps = 0;                          // own velocity, per axis
    double margin_m = 0;                                 // farthest a member strays from its cell
    double diameter_m = 0, spread = 0;
  };

 private:
  struct Body {
    Eigen::Vector3d centre;
    Eigen::Matrix3d to_unit;  // base offsets -> the unit sphere's frame
    SurfaceKind kind;
    double reflectivity, transmission;
  };
  template <typename Emit>
  void visit(const Population& pop, double t_s, const WaterSlice& slice, double reach_m,
             Emit&& emit) const noexcept;
  void add_body(const Eigen::Vector3d& c, const Eigen::Matrix3d& to_unit, SurfaceKind kind,
                double reflectivity, double transmission) noexcept;
  void add_fish(double t_s, const WaterSlice& slice) noexcept;
  double size_factor(double diameter_m) const noexcept;

  SimWaterConfig cfg_;
  Eigen::AlignedBox3d water_box_;  // the tank's water, base frame
  Eigen::Vector2d fish_centre_ = Eigen::Vector2d::Zero();
  std::uint64_t fish_key_ = 0;
  double wavenumber_ = 0;  // 2 pi / wavelength
  Population particles_pop_, bubbles_pop_;
  std::unique_ptr<WaterParticle[]> particles_;
  std::unique_ptr<Body[]> bodies_;
  int n_particles_ = 0, n_bodies_ = 0;
  std::uint64_t overflow_ = 0;
};

}  // namespace echosight
