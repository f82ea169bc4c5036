#include "pipeline/sim/sim_config.h"

#include <cmath>
#include <sstream>

namespace echosight {

SimConfig default_sim_config() { return SimConfig{}; }

int sim_object_id(const SimSceneConfig& s, const std::string& name) {
  if (name == "airplane") return s.airplane ? 1 : -1;
  if (name == "ship") return s.ship ? 2 : -1;
  if (name.rfind("mesh_", 0) != 0 || name.size() < 6 || name.size() > 8) return -1;
  int i = 0;
  for (std::size_t k = 5; k < name.size(); ++k) {
    if (name[k] < '0' || name[k] > '9') return -1;
    i = 10 * i + (name[k] - '0');
  }
  return i < static_cast<int>(s.meshes.size()) ? 3 + i : -1;
}

SimConfig quick_sim_config() {
  SimConfig c;
  c.trajectory.grid_passes = 1;
  c.trajectory.tilt_angles_deg = {25.0};
  c.trajectory.passes_per_tilt = 1;
  c.trajectory.pass_length_scale = 0.6;
  return c;
}

SimConfig flat_bottom_sim_config() {
  SimConfig c;
  c.scene.airplane = false;
  c.scene.ship = false;
  c.scene.tank_walls = false;
  c.scene.bed_undulation_amp_m = 0;
  c.scene.bed_stone_amp_m = 0;
  c.scene.bed_grit_amp_m = 0;
  c.trajectory.kind = SimTrajectoryConfig::Kind::kVertical;
  return c;
}

SimConfig calibration_sim_config() {
  SimConfig c = flat_bottom_sim_config();
  c.trajectory.kind = SimTrajectoryConfig::Kind::kCalibration;
  return c;
}

namespace {
bool pos(double v) { return std::isfinite(v) && v > 0; }
bool nonneg(double v) { return std::isfinite(v) && v >= 0; }

void validate_water(const SimWaterConfig& w, const SimSceneConfig& s, std::ostringstream& e) {
  const auto in = [](double v, double lo, double hi) {
    return std::isfinite(v) && v >= lo && v <= hi;
  };
  // Bounds keep the per-frame work bounded (WaterColumn's fixed capacities) and the model in
  // its range: particles smaller than the PSF, bubbles and fish smaller than the fan.
  if (!in(w.particles_per_litre, 0, 1e5)) e << "sim.water.particles_per_litre in [0, 1e5]; ";
  if (!in(w.particle_diameter_m, 1e-6, 2e-3))
    e << "sim.water.particle_diameter_m in [1e-6, 2e-3]; ";
  if (!in(w.particle_size_spread, 0, 0.9)) e << "sim.water.particle_size_spread in [0, 0.9]; ";
  if (!in(w.particle_reflectivity, 0, 10)) e << "sim.water.particle_reflectivity in [0, 10]; ";
  if (!in(w.particle_lifetime_s, 1e-3, 3600))
    e << "sim.water.particle_lifetime_s in [0.001, 3600]; ";
  if (!in(w.particle_drift_mps, 0, 0.5)) e << "sim.water.particle_drift_mps in [0, 0.5]; ";
  if (!in(w.particle_shadow, 0, 1)) e << "sim.water.particle_shadow in [0, 1]; ";
  if (!in(w.current_mps, 0, 1)) e << "sim.water.current_mps in [0, 1]; ";
  if (!in(w.current_heading_deg, -360, 360)) e << "sim.water.current_heading_deg in [-360, 360]; ";
  if (!in(w.bubbles_per_litre, 0, 1e4)) e << "sim.water.bubbles_per_litre in [0, 1e4]; ";
  if (!in(w.bubble_diameter_m, 1e-4, 0.02)) e << "sim.water.bubble_diameter_m in [1e-4, 0.02]; ";
  if (!in(w.bubble_rise_mps, 0, 2)) e << "sim.water.bubble_rise_mps in [0, 2]; ";
  if (!in(w.bubble_reflectivity, 0, 10)) e << "sim.water.bubble_reflectivity in [0, 10]; ";
  if (!in(w.bubble_shadow, 0, 1)) e << "sim.water.bubble_shadow in [0, 1]; ";
  if (w.fish < 0 || w.fish > 8) e << "sim.water.fish in [0, 8]; ";
  if (!in(w.fish_length_m, 1e-3, 0.3)) e << "sim.water.fish_length_m in [0.001, 0.3]; ";
  if (!in(w.fish_speed_mps, 0, 2)) e << "sim.water.fish_speed_mps in [0, 2]; ";
  if (!in(w.fish_height_m, 0, s.water_level_m))
    e << "sim.water.fish_height_m in [0, sim.scene.water_level_m]; ";
  if (!in(w.fish_path_radius_m, 0, 1)) e << "sim.water.fish_path_radius_m in [0, 1]; ";
  if (!in(w.fish_reflectivity, 0, 10)) e << "sim.water.fish_reflectivity in [0, 10]; ";
  if (!in(w.fish_shadow, 0, 1)) e << "sim.water.fish_shadow in [0, 1]; ";
}
}  // namespace

std::string SimConfig::validate() const {
  std::ostringstream e;
  const std::string f = fan.validate();
  if (!f.empty()) e << "sim.fan: " << f << "; ";
  if (fan.kind != FanGeometry::Kind::kConvex) e << "sim.fan: the simulator renders convex fans; ";
  if (!pos(fps)) e << "sim.fps must be > 0; ";
  if (!pos(pose_rate_hz)) e << "sim.pose_rate_hz must be > 0; ";
  if (!std::isfinite(video_delay_s) || std::fabs(video_delay_s) > 1.0)
    e << "sim.video_delay_s must be within [-1, 1]; ";
  if (!nonneg(pose_tail_s)) e << "sim.pose_tail_s must be >= 0; ";
  if (!image_to_probe.matrix().allFinite()) e << "sim.image_to_probe not finite; ";
  if (!probe_to_flange.matrix().allFinite()) e << "sim.probe_to_flange not finite; ";
  if (!probe_to_flange_error.matrix().allFinite()) e << "sim.probe_to_flange_error not finite; ";
  if (!probe_knock.matrix().allFinite() || !std::isfinite(probe_knock_at_s))
    e << "sim.probe_knock not finite; ";

  const SimSceneConfig& s = scene;
  if (!pos(s.tank_length_m) || !pos(s.tank_width_m) || !pos(s.tank_height_m))
    e << "sim.scene: tank size must be > 0; ";
  if (!pos(s.water_level_m) || s.water_level_m > s.tank_height_m)
    e << "sim.scene.water_level_m must be in (0, tank_height_m]; ";
  if (!pos(s.bed_thickness_m) || s.bed_thickness_m >= s.water_level_m)
    e << "sim.scene.bed_thickness_m must be in (0, water_level_m); ";
  if (!nonneg(s.bed_undulation_amp_m) || !nonneg(s.bed_stone_amp_m) || !nonneg(s.bed_grit_amp_m))
    e << "sim.scene: bed amplitudes must be >= 0; ";
  if (!pos(s.bed_undulation_size_m) || !pos(s.bed_stone_size_m) || !pos(s.bed_grit_size_m))
    e << "sim.scene: bed cell sizes must be > 0; ";
  if (s.bed_undulation_amp_m + s.bed_stone_amp_m + s.bed_grit_amp_m >= s.bed_thickness_m)
    e << "sim.scene: bed bumps must be smaller than bed_thickness_m; ";
  if (s.airplane && (!pos(s.airplane_length_m) || !nonneg(s.airplane_sink_m)))
    e << "sim.scene.airplane_length_m must be > 0, airplane_sink_m >= 0; ";
  if (s.ship && (!pos(s.ship_length_m) || !nonneg(s.ship_sink_m)))
    e << "sim.scene.ship_length_m must be > 0, ship_sink_m >= 0; ";
  for (double a : {s.airplane_pitch_deg, s.airplane_roll_deg, s.ship_pitch_deg, s.ship_roll_deg})
    if (!std::isfinite(a) || std::fabs(a) > 180)
      e << "sim.scene: tilt angles must be in [-180, 180]; ";
  if (!(s.mesh_tolerance_m >= 1e-7 && s.mesh_tolerance_m <= 1e-3))
    e << "sim.scene.mesh_tolerance_m must be in [1e-7, 1e-3]; ";
  for (std::size_t i = 0; i < s.meshes.size(); ++i) {
    const SimMeshObject& m = s.meshes[i];
    const std::string k = "sim.scene.mesh_" + std::to_string(i);
    if (m.path.empty()) e << k << ".path is empty; ";
    if (!pos(m.scale)) e << k << ".scale must be > 0; ";
    if (!std::isfinite(m.x_m) || !std::isfinite(m.y_m) || std::isinf(m.z_m) || !nonneg(m.sink_m))
      e << k << ": position must be finite, sink_m >= 0; ";
    if (m.label < -1 || m.label > 255 || m.default_label < 0 || m.default_label > 255)
      e << k << ": labels must be in 0..255 (label -1: from the file); ";
  }
  if (s.meshes.size() > 250) e << "sim.scene: at most 250 meshes; ";
  if (!s.remove.empty() && sim_object_id(s, s.remove) < 0)
    e << "sim.scene.remove: '" << s.remove
      << "' is not an object of the scene (\"airplane\" or \"ship\" when on, \"mesh_N\" for a "
         "configured sim.scene.mesh_N); ";
  const bool at_time = s.remove_at_s >= 0 && std::isfinite(s.remove_at_s);
  const bool after_pass = s.remove_after_pass > 0;
  if (!s.remove.empty() && at_time == after_pass)
    e << "sim.scene.remove: set exactly one of sim.scene.remove_at_s (the scan time the object "
         "goes, >= 0 s) and sim.scene.remove_after_pass (1 = after the first pass); ";
  if (s.remove.empty() && (s.remove_at_s >= 0 || after_pass))
    e << "sim.scene.remove_at_s or remove_after_pass is set but sim.scene.remove names no "
         "object; ";

  const SimTrajectoryConfig& t = trajectory;
  if (!pos(t.sweep_speed_mps)) e << "sim.trajectory.sweep_speed_mps must be > 0; ";
  if (!pos(t.probe_height_m)) e << "sim.trajectory.probe_height_m must be > 0; ";
  if (!nonneg(t.pass_margin_m)) e << "sim.trajectory.pass_margin_m must be >= 0; ";
  if (!pos(t.pass_length_scale)) e << "sim.trajectory.pass_length_scale must be > 0; ";
  if (!nonneg(t.ramp_s)) e << "sim.trajectory.ramp_s must be >= 0; ";
  if (t.grid_passes < 0 || t.passes_per_tilt < 0) e << "sim.trajectory: pass counts must be >= 0; ";
  const int tilt_passes = static_cast<int>(t.tilt_angles_deg.size()) * t.passes_per_tilt;
  using Kind = SimTrajectoryConfig::Kind;
  if (t.kind == Kind::kGridTilt && t.grid_passes + tilt_passes < 1)
    e << "sim.trajectory: no passes; ";
  if (t.kind == Kind::kTiltOnly && tilt_passes < 1)
    e << "sim.trajectory: kind tilt_only needs tilt_angles_deg and passes_per_tilt >= 1; ";
  if (t.kind == Kind::kVertical &&
      (!pos(t.vertical_duration_s) || !pos(t.vertical_period_s) ||
       !nonneg(t.vertical_amplitude_m) || t.vertical_amplitude_m >= t.probe_height_m))
    e << "sim.trajectory: vertical duration / period must be > 0, amplitude in [0, height); ";
  if (t.kind == Kind::kCalibration &&
      (!pos(t.calibration_duration_s) || t.calibration_passes < 1 ||
       !nonneg(t.calibration_pass_half_m) || !nonneg(t.calibration_tilt_deg) ||
       t.calibration_tilt_deg >= 45.0 || !nonneg(t.calibration_height_range_m) ||
       t.calibration_height_range_m >= t.probe_height_m))
    e << "sim.trajectory: calibration duration > 0, passes >= 1, tilt in [0, 45), height range "
         "in [0, height); ";
  if (t.kind == Kind::kFreehand) {
    if (!pos(t.freehand_duration_s) || !pos(t.freehand_speed_mps))
      e << "sim.trajectory.freehand_duration_s and freehand_speed_mps must be > 0; ";
    if (!nonneg(t.freehand_margin_m) || !nonneg(t.freehand_height_range_m) ||
        t.freehand_height_range_m >= t.probe_height_m)
      e << "sim.trajectory: freehand margin / height range must be >= 0 (range < height); ";
    if (!nonneg(t.freehand_tilt_deg) || t.freehand_tilt_deg >= 45.0 ||
        !nonneg(t.freehand_yaw_deg) || t.freehand_yaw_deg > 180.0)
      e << "sim.trajectory: freehand_tilt_deg in [0, 45), freehand_yaw_deg in [0, 180]; ";
  }
  for (double a : t.tilt_angles_deg)
    if (!std::isfinite(a) || std::fabs(a) >= 60.0)
      e << "sim.trajectory.tilt_angles_deg must be within (-60, 60); ";
  if (!nonneg(t.grid_pass_spacing_m) || !nonneg(t.tilt_pass_spacing_m))
    e << "sim.trajectory: pass spacings must be >= 0; ";
  if (!pos(t.transition_speed_mps) || !pos(t.transition_rate_deg_s) || !nonneg(t.min_transition_s))
    e << "sim.trajectory: transition speed / rate must be > 0; ";

  const SimRenderConfig& r = render;
  if (r.render_beams < 0 || r.render_beams == 1 || r.render_beams > 8192)
    e << "sim.render.render_beams must be 0 (auto) or in [2, 8192]; ";
  if (r.elevation_rays < 1 || r.elevation_rays > 9) e << "sim.render.elevation_rays in [1, 9]; ";
  if (!nonneg(r.slice_thickness_m)) e << "sim.render.slice_thickness_m must be >= 0; ";
  if (!(r.aline_step_px >= 0.1 && r.aline_step_px <= 2.0))
    e << "sim.render.aline_step_px must be in [0.1, 2]; ";
  if (!(r.lateral_beamwidth_deg >= 0 && r.lateral_beamwidth_deg <= 10))
    e << "sim.render.lateral_beamwidth_deg in [0, 10]; ";
  if (!pos(r.axial_sigma_m)) e << "sim.render.axial_sigma_m must be > 0; ";
  if (!pos(r.speed_of_sound_mps) || !pos(r.scanner_speed_of_sound_mps))
    e << "sim.render: speeds of sound must be > 0; ";
  if (!pos(r.dynamic_range_db)) e << "sim.render.dynamic_range_db must be > 0; ";
  if (r.reverb_count < 0 || r.reverb_count > 4) e << "sim.render.reverb_count in [0, 4]; ";
  if (!pos(r.frequency_mhz) || r.frequency_mhz > 50) e << "sim.render.frequency_mhz in (0, 50]; ";
  if (!nonneg(r.water_attenuation_db_per_cm_mhz2) ||
      !nonneg(r.turbidity_attenuation_db_per_cm_mhz) || !std::isfinite(r.tgc_db_per_cm) ||
      !nonneg(r.attenuation_db_per_cm))
    e << "sim.render: attenuations must be >= 0, tgc_db_per_cm finite; ";
  if (!pos(r.water_impedance_mrayl) || !pos(r.object_impedance_mrayl) ||
      !pos(r.gravel_impedance_mrayl) || !pos(r.wall_impedance_mrayl) ||
      r.object_impedance_mrayl == r.water_impedance_mrayl)
    e << "sim.render: impedances must be > 0, the object's unlike the water's; ";
  if (!nonneg(r.multipath_gain)) e << "sim.render.multipath_gain must be >= 0; ";
  const SimGrabConfig& g = grab;
  if (!(g.scanner_scale >= 1.0 && g.scanner_scale <= 4.0))
    e << "sim.grab.scanner_scale must be in [1, 4]; ";
  if (!(g.analog_noise >= 0 && g.analog_noise <= 50)) e << "sim.grab.analog_noise in [0, 50]; ";
  if (!(g.torn_probability >= 0 && g.duplicate_probability >= 0 &&
        g.torn_probability + g.duplicate_probability <= 0.5))
    e << "sim.grab: torn_probability, duplicate_probability >= 0, sum <= 0.5; ";
  if (!pos(r.gravel_tail_m) || !pos(r.ringdown_m)) e << "sim.render: decay lengths must be > 0; ";
  for (double v :
       {r.object_reflectivity, r.object_specular, r.object_specular_exp, r.object_diffuse,
        r.gravel_reflectivity, r.gravel_specular, r.gravel_specular_exp, r.gravel_diffuse,
        r.gravel_tail_amp, r.wall_reflectivity, r.shadow, r.reverb_coeff, r.volume_scatter,
        r.ringdown_amp, r.attenuation_db_per_cm, r.electronic_noise})
    if (!nonneg(v)) {
      e << "sim.render: amplitudes, exponents and noise must be >= 0; ";
      break;
    }

  if (!nonneg(pose_noise.position_sigma_m) || !nonneg(pose_noise.rotation_sigma_rad) ||
      !nonneg(pose_noise.stamp_jitter_s))
    e << "sim.pose_noise: sigmas must be >= 0; ";
  if (!(frame_drops.probability >= 0.0 && frame_drops.probability < 1.0))
    e << "sim.frame_drops.probability must be in [0, 1); ";
  if (!(frame_drops.burst_mean >= 1.0 && frame_drops.burst_mean <= 1000.0))
    e << "sim.frame_drops.burst_mean must be in [1, 1000]; ";
  if (pose_noise.stamp_jitter_s * 3.0 >= 0.5 / pose_rate_hz)
    e << "sim.pose_noise.stamp_jitter_s too large for the pose rate (stamps would reorder); ";
  validate_water(water, scene, e);

  std::string out = e.str();
  if (!out.empty()) out.resize(out.size() - 2);
  return out;
}

}  // namespace echosight
