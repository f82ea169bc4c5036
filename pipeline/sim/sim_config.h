#pragma once
// SimConfig: everything the built-in scan simulator is made of: the scene (tank, gravel bed,
// target objects), the rig (fan geometry and calibration chain), the scan trajectory, the image
// formation model and the pose noise. SI units throughout (metres, seconds, radians) unless a
// field's name says otherwise (_deg, _px, _db...). Every field and where its default comes from
// is documented in docs/simulator.md.
//
// `SimConfig{}` is the default tank scan (the same as default_sim_config()); quick_sim_config()
// is a short scan for tests. A plain struct: copy it, change fields, hand it to
// Simulation::create(), which validates it (validate() names the first bad field).
//
// Frames of reference (docs/simulator.md has a drawing):
//   base  = tank frame: origin at the inner tank corner on the tank floor, +x along the 0.6 m
//           length, +y along the 0.4 m width, +z up; the water fills 0 < z < water_level_m.
//   flange, probe, image: as in geometry/calibration.h (image pixels -> probe metres ->
//           flange -> base).
#include <Eigen/Geometry>
#include <cstdint>
#include <limits>
#include <string>
#include <vector>

#include "pipeline/geometry/calibration.h"
#include "pipeline/geometry/fan_geometry.h"

namespace echosight {

// The simulated scanner's fan: convex, 96 degrees, 820 x 616 frame (the Sonoscape A6V's VGA
// output as grabbed), apex 20 px above the top edge, image from 13.2 mm (the C612 micro-convex
// face) to 118.8 mm from the apex at 0.22 mm/px.
inline FanGeometry default_sim_fan() {
  FanGeometry f;
  f.kind = FanGeometry::Kind::kConvex;
  f.image_width = 820;
  f.image_height = 616;
  f.origin_x_px = 410.0;
  f.origin_y_px = -20.0;
  f.radius_start_px = 60.0;
  f.radius_stop_px = 540.0;
  f.angle_min_rad = -0.8377580409572781;  // -48 degrees
  f.angle_max_rad = 0.8377580409572781;   // +48 degrees
  return f;
}
inline constexpr double kSimMmPerPx = 0.22;

// Default hand-eye calibration: the probe's apex 0.120 m out along the flange's z axis (the tool
// axis, pointing down while scanning) and 3 mm / -2 mm off-axis in flange x / y (a real bracket
// is never centred); the probe is rotated +90 degrees about flange z (probe x = flange y,
// probe y = -flange x, probe z = flange z), so an ImageToProbe / ProbeToFlange mix-up shows.
inline Eigen::Isometry3d default_sim_probe_to_flange() {
  Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
  t.linear() =
      Eigen::AngleAxisd(0.5 * 3.14159265358979323846, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  t.translation() = Eigen::Vector3d(0.003, -0.002, 0.120);
  return t;
}

// A user mesh placed in the tank (sim.scene.mesh_N.*): loaded by mesh_io.h, scaled, rotated
// (roll about x, then pitch about y, then yaw about z) and put at (x_m, y_m); with z_m NaN it
// rests on the bed: its lowest point sink_m below the mean gravel top (partly buried for a
// larger sink_m).
struct SimMeshObject {
  std::string path;    // .stl, .obj or .ply (relative paths: to the config file)
  double scale = 1.0;  // file units -> metres (0.001 for millimetres)
  double x_m = 0.3, y_m = 0.2;
  double z_m = std::numeric_limits<double>::quiet_NaN();  // NaN: rest on the bed
  double sink_m = 0.0;
  double yaw_deg = 0, pitch_deg = 0, roll_deg = 0;
  int label = -1;         // -1: the labels in the file (mesh_io.h), else every face gets this label
  int default_label = 0;  // faces the file leaves unlabelled
};

struct SimSceneConfig {
  double tank_length_m = 0.6;   // inner size along base x
  double tank_width_m = 0.4;    // inner size along base y
  double tank_height_m = 0.15;  // inner size along base z (rim)
  double water_level_m = 0.14;  // water surface height; walls are surfaces up to here
  bool tank_walls = true;       // the four side walls are reflectors (label 0)

  // Gravel bed: a height field z = h(x, y), mean bed_thickness_m, made of three octaves of
  // seeded value noise (a gentle undulation, stone-sized bumps, grit).
  double bed_thickness_m = 0.025;       // mean top of the gravel above the tank floor
  double bed_undulation_amp_m = 0.003;  // amplitude of the large-scale undulation
  double bed_undulation_size_m = 0.08;  // its lattice cell size
  double bed_stone_amp_m = 0.0015;      // amplitude of the stone-sized bumps
  double bed_stone_size_m = 0.010;      // their lattice cell size (roughly stone diameter)
  double bed_grit_amp_m = 0.0004;       // amplitude of the fine grit
  double bed_grit_size_m = 0.004;       // its lattice cell size

  // The procedural airplane (parts: body=1, wing=2, tail=3, engine=4), lying belly-down.
  bool airplane = true;
  double airplane_x_m = 0.30;        // centre (mid-fuselage) in base x
  double airplane_y_m = 0.20;        // ... and base y
  double airplane_yaw_deg = 15.0;    // nose direction, from +x towards +y
  double airplane_length_m = 0.175;  // nose to tail (all parts scale with it)
  double airplane_sink_m = 0.002;    // how deep the fuselage bottom sits in the gravel

  // Optional second object: a small ship (label 5), off by default.
  bool ship = false;
  double ship_x_m = 0.13;
  double ship_y_m = 0.11;
  double ship_yaw_deg = -30.0;
  double ship_length_m = 0.12;
  double ship_sink_m = 0.003;

  // Tilt of the procedural objects (degrees; 0 = upright). A tilted object still rests on the
  // bed: its lowest point sits airplane_sink_m / ship_sink_m below the mean gravel top.
  double airplane_pitch_deg = 0.0;  // nose down > 0
  double airplane_roll_deg = 0.0;   // right wing down > 0
  double ship_pitch_deg = 0.0;
  double ship_roll_deg = 0.0;

  // Ray casting: the procedural objects as triangle meshes through a BVH (tessellated from
  // their primitives to within mesh_tolerance_m), or (false) the exact SDF ray marching. Their
  // SDFs stay the ground truth (distance, labels, surface samples) either way.
  bool objects_as_meshes = true;
  double mesh_tolerance_m = 1e-5;  // tessellation chord error

  std::vector<SimMeshObject> meshes;  // user meshes (object ids 3, 4, ... in this order)

  // A changing scene (issue 22 item 5, docs/accuracy.md "A changing scene"): the object named
  // `remove` ("airplane", "ship" or "mesh_N"; empty: none) is taken out of the tank at scan
  // time remove_at_s (frame time k / fps, >= 0 and before the scan's end): later frames get no
  // echo from it and no shadow behind it. The ground truth (Scene's distance, labels and surface
  // samples, truth_visible) is the scene at the end of the scan, without it: what the map
  // should converge to.
  std::string remove;
  double remove_at_s = -1;
  // Instead of a time: the middle of the transition after this pass of the trajectory (1 = the
  // first pass; 0 = unset), which Simulation turns into remove_at_s. It follows the trajectory
  // when its passes change length (echosight-accuracy --quick).
  int remove_after_pass = 0;
};

// The object id (scene.h: 1 airplane, 2 ship, 3 + i mesh_i) of the object `name` names when it
// is in the scene `s`, else -1.
int sim_object_id(const SimSceneConfig& s, const std::string& name);

struct SimTrajectoryConfig {
  // Sweeps: straight passes along the sweep direction (base x rotated by sweep_yaw_deg), the
  // probe looking down, the image plane across the sweep; the passes cover the objects' box.
  double sweep_speed_mps = 0.030;     // cruise speed of a pass (1 mm per frame at 30 fps)
  double sweep_yaw_deg = 0.0;         // sweep direction in the base xy plane, from +x
  double probe_height_m = 0.105;      // apex height above the tank floor during level passes
  double pass_margin_m = 0.02;        // passes start / end this far beyond the objects' box
  double pass_length_scale = 1.0;     // < 1 shortens every pass about the box centre (short scans)
  double ramp_s = 0.5;                // smooth speed-up / slow-down at each end of a pass
  int grid_passes = 3;                // level passes, side by side
  double grid_pass_spacing_m = 0.04;  // between level passes (across the sweep)
  // Tilted passes: the probe rolled about the sweep direction (the fan tilted in its own plane)
  // by each angle, offset sideways so the central beam still hits the objects' centre.
  std::vector<double> tilt_angles_deg = {25.0, -25.0};
  int passes_per_tilt = 2;
  double tilt_pass_spacing_m = 0.04;
  // Transitions between passes: minimum-jerk moves (rest to rest), frames keep coming.
  double transition_speed_mps = 0.03;   // mean translation speed of a transition
  double transition_rate_deg_s = 15.0;  // mean rotation rate of a transition
  double min_transition_s = 1.0;        // shortest transition

  // Which scan: the grid of level passes then the tilted ones (the paper's protocol), the
  // tilted passes only, or a freehand-like wander (a hand-guided probe: position, height and
  // orientation drift smoothly and randomly within the limits below, seeded by SimConfig::seed).
  // kVertical: the probe level over the middle of the objects' box, bobbing up and down
  // (sinusoidal height, the motion PLUS's temporal calibration asks for over a flat bottom).
  // kCalibration (echosight-calibrate, docs/calibration.md): over the box centre, passes out
  // and back along a direction that turns through 180 degrees over the scan (passes in every
  // direction), the probe tilted in its image plane and out of it (about two axes) and moving
  // up and down, each on its own period, so every calibration parameter shows in the echoes.
  enum class Kind { kGridTilt, kTiltOnly, kFreehand, kVertical, kCalibration };
  Kind kind = Kind::kGridTilt;
  double freehand_duration_s = 40.0;      // length of the freehand scan
  double freehand_speed_mps = 0.02;       // mean translation speed of the wander (approximate)
  double freehand_margin_m = 0.01;        // the apex stays within the objects' box + this (xy)
  double freehand_height_range_m = 0.01;  // apex height wanders probe_height_m +- this
  double freehand_tilt_deg = 20.0;        // roll and pitch stay within +- this
  double freehand_yaw_deg = 30.0;         // yaw about the vertical stays within sweep_yaw +- this
  std::uint64_t freehand_seed = 1;        // Simulation sets it to SimConfig::seed
  double vertical_duration_s = 12.0;      // kVertical: length of the scan
  double vertical_amplitude_m = 0.010;    // height swing about probe_height_m (+- this)
  double vertical_period_s = 2.0;         // one up-and-down
  double calibration_duration_s = 60.0;   // kCalibration: length of the scan
  int calibration_passes = 3;             // out-and-back passes (directions over 180 degrees)
  double calibration_pass_half_m = 0.05;  // each pass swings +- this about the box centre
  double calibration_tilt_deg = 15.0;     // in-plane and out-of-plane tilt amplitude
  double calibration_height_range_m = 0.01;  // apex height swings probe_height_m +- this
};

struct SimRenderConfig {
  // Beams and slice: rays cast per frame = render_beams * elevation_rays.
  int render_beams = 0;                // rendering beams across the fan; 0 = auto (see docs)
  int elevation_rays = 3;              // rays across the slice thickness (1 = ideal thin slice)
  double slice_thickness_m = 1.5e-3;   // elevation beam width (FWHM) the rays span
  double aline_step_px = 0.5;          // range sampling of the A-lines, pixels along the beam
  double lateral_beamwidth_deg = 0.8;  // lateral beam width (FWHM of the beam-to-beam blur)
  double axial_sigma_m = 0.25e-3;      // axial point-spread (Gaussian sigma)

  // Echo strengths (linear amplitude; 1.0 maps to full white before speckle).
  double object_reflectivity = 1.0;   // PLA: strong
  double object_specular = 0.75;      // specular lobe weight: cos^n of the incidence angle
  double object_specular_exp = 8.0;   // n
  double object_diffuse = 0.25;       // diffuse (Lambert-like) weight: cos
  double gravel_reflectivity = 0.30;  // gravel: rough, weaker
  double gravel_specular = 0.25;
  double gravel_specular_exp = 2.0;
  double gravel_diffuse = 0.75;
  double gravel_tail_m = 2.0e-3;       // exponential decay length of scatter inside the gravel
  double gravel_tail_amp = 0.35;       // that tail's start, relative to the bed echo
  double wall_reflectivity = 0.6;      // tank walls (smooth plastic)
  double shadow = 0.08;                // amplitude transmitted past an object (acoustic shadow)
  double reverb_coeff = 0.35;          // k-th reverberation: A * (reverb_coeff * A)^(k-1)
  int reverb_count = 2;                // copies at 2x and 3x the depth from the probe face
  double volume_scatter = 0.0065;      // turbidity (talc) backscatter level in the water
  double ringdown_amp = 0.01;          // near-field ring-down at the probe face
  double ringdown_m = 1.5e-3;          // its decay length
  double attenuation_db_per_cm = 0.4;  // other two-way loss (spreading, focusing) after TGC
  double speed_of_sound_mps = 1480.0;  // water (20 C)
  double scanner_speed_of_sound_mps = 1480.0;  // what the scanner assumes to compute depth

  // Frequency-dependent attenuation (one way, applied there and back) and the scanner's
  // time-gain compensation. Net two-way loss per cm = attenuation_db_per_cm
  // + 2 (water f^2 + turbidity f) - tgc_db_per_cm; the default TGC gains back the water.
  double frequency_mhz = 6.5;                        // centre frequency of the probe
  double water_attenuation_db_per_cm_mhz2 = 0.0022;  // water at 20 C (~ f^2)
  double turbidity_attenuation_db_per_cm_mhz = 0.0;  // talc suspension (~ f), e.g. 0.1..0.5
  double tgc_db_per_cm = 0.186;                      // two-way gain per cm of depth

  // Echo strength from the acoustic impedance mismatch (off: the *_reflectivity values):
  // reflectivity = |R(Z)| / |R(object Z)| * object_reflectivity, R = (Z - Zw) / (Z + Zw).
  bool impedance_model = false;
  double water_impedance_mrayl = 1.48;   // 1000 kg/m^3 * 1480 m/s
  double object_impedance_mrayl = 2.70;  // PLA: 1240 kg/m^3 * ~2180 m/s
  double gravel_impedance_mrayl = 3.6;   // water-saturated gravel (effective medium)
  double wall_impedance_mrayl = 3.2;     // PMMA / acrylic tank wall

  // Multipath: the central ray's specular reflection off the first surface (bed, object, tank
  // wall) travels on; what it hits scatters back the same way and shows on the same beam at
  // the longer range (the mirror artefact). Amplitude gain * Rspec^2 * echo of the 2nd surface.
  double multipath_gain = 1.0;  // 0: off

  // Display.
  double dynamic_range_db = 50.0;   // log compression: amplitude 1.0 -> 255, -DR dB -> 0
  double electronic_noise = 0.003;  // additive Gaussian noise sigma (linear amplitude)
  bool overlays = true;             // scanner text, depth scale and logo outside the fan
};

struct SimPoseNoiseConfig {
  double position_sigma_m = 3.0e-5;    // per axis (UR5 repeatability 0.1 mm ~ 3 sigma)
  double rotation_sigma_rad = 8.7e-5;  // per axis, small-angle (0.005 degrees)
  double stamp_jitter_s = 1.5e-4;      // host time-stamp jitter (sigma, clipped at 3 sigma)
};

// Frames the capture loses (a USB grabber under load, a torn frame thrown away): a two-state
// (Gilbert) chain per frame, seeded: a drop burst starts with `probability` and each further
// frame of a burst is lost with probability 1 - 1 / burst_mean (the mean burst length).
// The scanner's frame numbers (FrameInfo::source_index) keep counting, so the gaps show; the
// grabber counts the missing frames (summary.json frames.source_gaps).
struct SimFrameDropConfig {
  double probability = 0.0;  // chance that a drop burst starts at a frame (0 = none)
  double burst_mean = 1.0;   // mean frames per burst (>= 1)
};

// What the video grabber does to the scanner's picture (docs/simulator.md "Screen grab"): the
// scanner draws its display (fan, overlays) at scanner_scale times the grabbed frame's size and
// the grabber resamples it (area average, as a VGA capture scaler does) to the frame size the
// [fan] geometry describes; analog noise on the VGA line; now and then a torn frame (the rows
// below a random line still from the previous frame: the grabber read the buffer while the
// scanner was writing it) or a duplicated one (the previous frame delivered again). Torn and
// duplicated frames are drawn per frame from the seed and counted (Simulation).
struct SimGrabConfig {
  double scanner_scale = 1.0;            // scanner display pixels per grabbed pixel, in [1, 4]
  double analog_noise = 1.0;             // grey-level sigma added after resampling (0: none)
  double torn_probability = 0.002;       // chance that a frame is torn
  double duplicate_probability = 0.002;  // chance that a frame repeats the previous one
};

// The water column (docs/simulator.md "Water column"): what floats between the probe and the
// surfaces in dark, turbid water, each an echo in front of the surface on its beam. Off by
// default (no particles, no bubbles, no fish): the frames are then exactly those without it.
struct SimWaterConfig {
  // Suspended particles (silt, sand grains, plankton): scatterers smaller than the PSF, so each
  // shows as the PSF (axial sigma x lateral beam width x slice), brightness set by its size.
  double particles_per_litre = 0.0;     // number density in the water (0: none)
  double particle_diameter_m = 0.2e-3;  // nominal diameter
  double particle_size_spread = 0.5;    // diameters uniform in nominal * [1 - spread, 1 + spread]
  double particle_reflectivity = 0.05;  // peak echo of a nominal particle in the slice centre
                                        // (linear, before attenuation; 1.0 = PLA head-on)
  double particle_lifetime_s = 0.1;     // each lasts this long, then one appears elsewhere
  double particle_drift_mps = 0.005;    // random velocity per particle (sigma per axis)
  double particle_shadow = 0.97;        // amplitude transmitted past a particle (per beam)
  // The current that carries particles and bubbles (horizontal, base frame).
  double current_mps = 0.01;
  double current_heading_deg = 0.0;  // from +x towards +y
  // Rising gas bubbles: spheres, bright, shadowing what lies behind them on their rays.
  double bubbles_per_litre = 0.0;     // number density (0: none)
  double bubble_diameter_m = 2.0e-3;  // all the same size
  double bubble_rise_mps = 0.25;      // rise speed along base +z
  double bubble_reflectivity = 1.0;   // gas-water interface: as bright as PLA head-on
  double bubble_shadow = 0.3;         // amplitude transmitted past a bubble
  // Fish: ellipsoids swimming horizontal circles round the objects' box centre.
  int fish = 0;                      // how many (0: none, at most 8)
  double fish_length_m = 0.05;       // body 1 x 0.15 x 0.22 of this (length, width, height)
  double fish_speed_mps = 0.05;      // along the path
  double fish_height_m = 0.06;       // path height above the tank floor
  double fish_path_radius_m = 0.04;  // mean radius of the circles (each fish 0.75..1.25 x)
  double fish_reflectivity = 0.15;   // flesh is close to water: a weak, diffuse echo
  double fish_shadow = 0.5;          // amplitude transmitted past a fish

  bool enabled() const { return particles_per_litre > 0 || bubbles_per_litre > 0 || fish > 0; }
};

struct SimConfig {
  std::uint64_t seed = 1;  // one seed drives the bed, the speckle and every noise draw
  bool noise = true;       // false: exact poses and stamps, no speckle, no electronic noise

  double fps = 30.0;            // frames per second (frame k is the scene at k / fps)
  double pose_rate_hz = 125.0;  // UR RTDE rate
  double video_delay_s =
      0.0;  // added to every frame stamp (capture latency to calibrate; may be < 0)
  double pose_tail_s = 0.1;  // poses continue this long past the last frame

  FanGeometry fan = default_sim_fan();
  Eigen::Affine3d image_to_probe =
      image_to_probe_from_fan(default_sim_fan(), kSimMmPerPx, kSimMmPerPx);
  Eigen::Isometry3d probe_to_flange = default_sim_probe_to_flange();
  // The simulated rig's true bracket, when it is not the configured calibration.probe_to_flange
  // (sim.probe_to_flange; sim_config_for uses it instead of the config's), times a known
  // hand-eye error (sim.probe_to_flange_error_mm / _deg, in the probe frame): the pipeline then
  // back-projects with a bracket that is off by it. Defaults: the config's bracket, exact.
  bool rig_probe_to_flange_set = false;
  Eigen::Isometry3d rig_probe_to_flange = Eigen::Isometry3d::Identity();
  Eigen::Isometry3d probe_to_flange_error = Eigen::Isometry3d::Identity();
  // A knock (docs/calibration.md "Live health"): from probe_knock_at_s of the scan on (frame
  // time k / fps), the rig's bracket is probe_to_flange * probe_knock (sim.probe_knock_mm /
  // _deg, in the probe frame), as if the probe holder was bumped mid-run; the pipeline goes on
  // with the calibration it had. Negative: no knock.
  double probe_knock_at_s = -1;
  Eigen::Isometry3d probe_knock = Eigen::Isometry3d::Identity();

  SimSceneConfig scene;
  SimTrajectoryConfig trajectory;
  SimRenderConfig render;
  SimPoseNoiseConfig pose_noise;
  SimFrameDropConfig frame_drops;
  SimGrabConfig grab;
  SimWaterConfig water;

  // Empty when usable, else what is wrong (names the field).
  std::string validate() const;
};

SimConfig default_sim_config();
// A short scan for tests: one level pass and one tilted pass over a shortened length, ~12 s.
SimConfig quick_sim_config();
// Temporal calibration scene: no objects, no walls, a flat bed (all bumps 0), the probe moving
// up and down above it (Kind::kVertical).
SimConfig flat_bottom_sim_config();
// Calibration scene (echosight-calibrate): the flat bottom with the calibration motion
// (Kind::kCalibration): passes in several directions, tilts about two axes, height changes.
SimConfig calibration_sim_config();

}  // namespace echosight
