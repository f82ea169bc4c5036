#include "pipeline/config/sim_section.h"

#include <filesystem>
#include <string>

#include "pipeline/geometry/angles.h"

namespace echosight {

namespace {
constexpr int kMaxSimMeshes = 8;  // sim.scene.mesh_0 .. mesh_7
}  // namespace

void read_sim_section(ConfigReader& r, SimConfig* s) {
  std::string preset = "default";
  r.get("sim.preset", &preset, {"default", "quick", "flat_bottom", "calibration"});
  if (preset == "quick") *s = quick_sim_config();
  if (preset == "flat_bottom") *s = flat_bottom_sim_config();
  if (preset == "calibration") *s = calibration_sim_config();
  long long seed = static_cast<long long>(s->seed);
  r.get("sim.seed", &seed, 0, (1LL << 62));
  s->seed = static_cast<std::uint64_t>(seed);
  r.get("sim.noise", &s->noise);
  r.get("sim.fps", &s->fps, 1, 1000);
  r.get("sim.pose_rate_hz", &s->pose_rate_hz, 1, 10000);
  r.get("sim.video_delay_s", &s->video_delay_s, -1, 1);

  SimSceneConfig& sc = s->scene;
  r.get("sim.scene.airplane", &sc.airplane);
  r.get("sim.scene.ship", &sc.ship);
  r.get("sim.scene.airplane_x_m", &sc.airplane_x_m, 0, 10);
  r.get("sim.scene.airplane_y_m", &sc.airplane_y_m, 0, 10);
  r.get("sim.scene.airplane_yaw_deg", &sc.airplane_yaw_deg, -360, 360);
  r.get("sim.scene.airplane_sink_m", &sc.airplane_sink_m, 0, 0.1);
  r.get("sim.scene.tank_walls", &sc.tank_walls);
  // Scene objects and meshes (issue 3, docs/simulator.md "Scene meshes").
  r.get("sim.scene.airplane_pitch_deg", &sc.airplane_pitch_deg, -180, 180);
  r.get("sim.scene.airplane_roll_deg", &sc.airplane_roll_deg, -180, 180);
  r.get("sim.scene.ship_x_m", &sc.ship_x_m, 0, 10);
  r.get("sim.scene.ship_y_m", &sc.ship_y_m, 0, 10);
  r.get("sim.scene.ship_yaw_deg", &sc.ship_yaw_deg, -360, 360);
  r.get("sim.scene.ship_sink_m", &sc.ship_sink_m, 0, 0.1);
  r.get("sim.scene.ship_pitch_deg", &sc.ship_pitch_deg, -180, 180);
  r.get("sim.scene.ship_roll_deg", &sc.ship_roll_deg, -180, 180);
  r.get("sim.scene.objects_as_meshes", &sc.objects_as_meshes);
  r.get("sim.scene.mesh_tolerance_m", &sc.mesh_tolerance_m, 1e-7, 1e-3);
  for (int i = 0; i < kMaxSimMeshes; ++i) {
    const std::string k = "sim.scene.mesh_" + std::to_string(i);
    SimMeshObject mo;
    r.get(k + ".path", &mo.path);
    r.get(k + ".scale", &mo.scale, 1e-9, 1e3);
    r.get(k + ".x_m", &mo.x_m, -10, 10);
    r.get(k + ".y_m", &mo.y_m, -10, 10);
    double z = -1e9;
    r.get(k + ".z_m", &z, -10, 10);
    r.get(k + ".sink_m", &mo.sink_m, 0, 1);
    r.get(k + ".yaw_deg", &mo.yaw_deg, -360, 360);
    r.get(k + ".pitch_deg", &mo.pitch_deg, -180, 180);
    r.get(k + ".roll_deg", &mo.roll_deg, -180, 180);
    r.get(k + ".label", &mo.label, -1, 255);
    r.get(k + ".default_label", &mo.default_label, 0, 255);
    if (!r.has(k + ".path")) continue;
    if (r.has(k + ".z_m")) mo.z_m = z;
    // Relative paths are relative to the config file.
    const std::filesystem::path path(mo.path);
    if (path.is_relative() && !r.file().empty())
      mo.path = (std::filesystem::path(r.file()).parent_path() / path).lexically_normal().string();
    sc.meshes.push_back(mo);
  }

  // A changing scene (issue 22 item 5): an object taken out mid-run; validate() checks the name.
  r.get("sim.scene.remove", &sc.remove);
  r.get("sim.scene.remove_at_s", &sc.remove_at_s, 0, 86400);
  r.get("sim.scene.remove_after_pass", &sc.remove_after_pass, 1, 10000);

  SimTrajectoryConfig& t = s->trajectory;
  r.get("sim.trajectory.sweep_speed_mps", &t.sweep_speed_mps, 1e-4, 1.0);
  r.get("sim.trajectory.probe_height_m", &t.probe_height_m, 0.01, 1.0);
  r.get("sim.trajectory.pass_length_scale", &t.pass_length_scale, 0.05, 1.0);
  r.get("sim.trajectory.grid_passes", &t.grid_passes, 0, 100);
  r.get("sim.trajectory.grid_pass_spacing_m", &t.grid_pass_spacing_m, 0, 1);
  r.get_vector("sim.trajectory.tilt_angles_deg", &t.tilt_angles_deg, 16);
  r.get("sim.trajectory.passes_per_tilt", &t.passes_per_tilt, 0, 100);

  // Motion (issue 3): trajectory kind, freehand / vertical wander, speeds, dropped frames.
  {
    using Kind = SimTrajectoryConfig::Kind;
    static const char* const kKinds[] = {"grid_tilt", "tilt_only", "freehand", "vertical",
                                         "calibration"};
    std::string kind = kKinds[static_cast<int>(t.kind)];
    r.get("sim.trajectory.kind", &kind,
          {"grid_tilt", "tilt_only", "freehand", "vertical", "calibration"});
    for (int i = 0; i < 5; ++i)
      if (kind == kKinds[i]) t.kind = static_cast<Kind>(i);
  }
  r.get("sim.trajectory.sweep_yaw_deg", &t.sweep_yaw_deg, -360, 360);
  r.get("sim.trajectory.transition_speed_mps", &t.transition_speed_mps, 1e-4, 1.0);
  r.get("sim.trajectory.tilt_pass_spacing_m", &t.tilt_pass_spacing_m, 0, 1);
  r.get("sim.trajectory.freehand_duration_s", &t.freehand_duration_s, 0.1, 86400);
  r.get("sim.trajectory.freehand_speed_mps", &t.freehand_speed_mps, 1e-4, 1.0);
  r.get("sim.trajectory.freehand_margin_m", &t.freehand_margin_m, 0, 1);
  r.get("sim.trajectory.freehand_height_range_m", &t.freehand_height_range_m, 0, 0.5);
  r.get("sim.trajectory.freehand_tilt_deg", &t.freehand_tilt_deg, 0, 44);
  r.get("sim.trajectory.freehand_yaw_deg", &t.freehand_yaw_deg, 0, 180);
  r.get("sim.trajectory.vertical_duration_s", &t.vertical_duration_s, 0.1, 3600);
  r.get("sim.trajectory.vertical_amplitude_m", &t.vertical_amplitude_m, 0, 0.1);
  r.get("sim.trajectory.vertical_period_s", &t.vertical_period_s, 0.05, 100);
  r.get("sim.trajectory.calibration_duration_s", &t.calibration_duration_s, 0.1, 3600);
  r.get("sim.trajectory.calibration_passes", &t.calibration_passes, 1, 100);
  r.get("sim.trajectory.calibration_pass_half_m", &t.calibration_pass_half_m, 0, 0.5);
  r.get("sim.trajectory.calibration_tilt_deg", &t.calibration_tilt_deg, 0, 44);
  r.get("sim.trajectory.calibration_height_range_m", &t.calibration_height_range_m, 0, 0.5);
  // The simulated rig's true bracket and a known hand-eye error (issue #25, docs/calibration.md).
  {
    double m[16];
    if (r.get_array("sim.probe_to_flange", m, 16)) {
      Eigen::Matrix4d t;
      for (int i = 0; i < 16; ++i) t(i / 4, i % 4) = m[i];
      const Eigen::Matrix3d rot = t.topLeftCorner<3, 3>();
      if ((rot * rot.transpose() - Eigen::Matrix3d::Identity()).norm() > 1e-4 ||
          rot.determinant() < 0 || t.row(3) != Eigen::RowVector4d(0, 0, 0, 1)) {
        r.error("sim.probe_to_flange",
                "not a rigid transform (rotation must be orthonormal, last row 0 0 0 1)");
      } else {
        s->rig_probe_to_flange.matrix() = t;
        s->rig_probe_to_flange_set = true;
      }
    }
    double e[3];
    Eigen::Vector3d t_mm = Eigen::Vector3d::Zero(), r_deg = Eigen::Vector3d::Zero();
    if (r.get_array("sim.probe_to_flange_error_mm", e, 3)) t_mm = Eigen::Vector3d(e[0], e[1], e[2]);
    if (r.get_array("sim.probe_to_flange_error_deg", e, 3))
      r_deg = Eigen::Vector3d(e[0], e[1], e[2]);
    if (t_mm.norm() > 100)
      r.error("sim.probe_to_flange_error_mm", "the injected error must stay within 100 mm");
    if (r_deg.norm() > 45)
      r.error("sim.probe_to_flange_error_deg", "the injected error must stay within 45 degrees");
    s->probe_to_flange_error = Eigen::Isometry3d::Identity();
    const double angle = r_deg.norm() * kDeg;
    if (angle > 0)
      s->probe_to_flange_error.linear() =
          Eigen::AngleAxisd(angle, r_deg.normalized()).toRotationMatrix();
    s->probe_to_flange_error.translation() = 1e-3 * t_mm;
  }
  // A knock of the bracket mid-run (the live health figure's test, docs/calibration.md).
  {
    r.get("sim.probe_knock_at_s", &s->probe_knock_at_s, -1, 86400);
    double e[3];
    Eigen::Vector3d t_mm = Eigen::Vector3d::Zero(), r_deg = Eigen::Vector3d::Zero();
    if (r.get_array("sim.probe_knock_mm", e, 3)) t_mm = Eigen::Vector3d(e[0], e[1], e[2]);
    if (r.get_array("sim.probe_knock_deg", e, 3)) r_deg = Eigen::Vector3d(e[0], e[1], e[2]);
    if (t_mm.norm() > 100) r.error("sim.probe_knock_mm", "the knock must stay within 100 mm");
    if (r_deg.norm() > 45) r.error("sim.probe_knock_deg", "the knock must stay within 45 degrees");
    s->probe_knock = Eigen::Isometry3d::Identity();
    const double angle = r_deg.norm() * kDeg;
    if (angle > 0)
      s->probe_knock.linear() = Eigen::AngleAxisd(angle, r_deg.normalized()).toRotationMatrix();
    s->probe_knock.translation() = 1e-3 * t_mm;
  }
  r.get("sim.frame_drops.probability", &s->frame_drops.probability, 0, 0.99);
  r.get("sim.frame_drops.burst_mean", &s->frame_drops.burst_mean, 1, 1000);

  r.get("sim.render.elevation_rays", &s->render.elevation_rays, 1, 9);
  r.get("sim.render.overlays", &s->render.overlays);
  r.get("sim.render.attenuation_db_per_cm", &s->render.attenuation_db_per_cm, 0, 10);
  r.get("sim.render.volume_scatter", &s->render.volume_scatter, 0, 1);
  // Image formation (issue 3): frequency-dependent attenuation, TGC, impedances, multipath.
  SimRenderConfig& rc = s->render;
  r.get("sim.render.frequency_mhz", &rc.frequency_mhz, 0.5, 50);
  r.get("sim.render.water_attenuation_db_per_cm_mhz2", &rc.water_attenuation_db_per_cm_mhz2, 0, 1);
  r.get("sim.render.turbidity_attenuation_db_per_cm_mhz", &rc.turbidity_attenuation_db_per_cm_mhz,
        0, 5);
  r.get("sim.render.tgc_db_per_cm", &rc.tgc_db_per_cm, -10, 10);
  r.get("sim.render.impedance_model", &rc.impedance_model);
  r.get("sim.render.water_impedance_mrayl", &rc.water_impedance_mrayl, 1e-4, 100);
  r.get("sim.render.object_impedance_mrayl", &rc.object_impedance_mrayl, 1e-4, 100);
  r.get("sim.render.gravel_impedance_mrayl", &rc.gravel_impedance_mrayl, 1e-4, 100);
  r.get("sim.render.wall_impedance_mrayl", &rc.wall_impedance_mrayl, 1e-4, 100);
  r.get("sim.render.multipath_gain", &rc.multipath_gain, 0, 10);
  r.get("sim.render.shadow", &rc.shadow, 0, 1);
  r.get("sim.render.reverb_count", &rc.reverb_count, 0, 4);
  r.get("sim.render.axial_sigma_m", &rc.axial_sigma_m, 1e-5, 1e-2);
  r.get("sim.render.electronic_noise", &rc.electronic_noise, 0, 1);
  // Screen grab (issue 3): display resampling, analog noise, torn / duplicated frames.
  r.get("sim.grab.scanner_scale", &s->grab.scanner_scale, 1, 4);
  r.get("sim.grab.analog_noise", &s->grab.analog_noise, 0, 50);
  r.get("sim.grab.torn_probability", &s->grab.torn_probability, 0, 0.5);
  r.get("sim.grab.duplicate_probability", &s->grab.duplicate_probability, 0, 0.5);

  // The water column (issue 22): particles, bubbles, fish (docs/simulator.md "Water column").
  SimWaterConfig& w = s->water;
  r.get("sim.water.particles_per_litre", &w.particles_per_litre, 0, 1e5);
  r.get("sim.water.particle_diameter_m", &w.particle_diameter_m, 1e-6, 2e-3);
  r.get("sim.water.particle_size_spread", &w.particle_size_spread, 0, 0.9);
  r.get("sim.water.particle_reflectivity", &w.particle_reflectivity, 0, 10);
  r.get("sim.water.particle_lifetime_s", &w.particle_lifetime_s, 1e-3, 3600);
  r.get("sim.water.particle_drift_mps", &w.particle_drift_mps, 0, 0.5);
  r.get("sim.water.particle_shadow", &w.particle_shadow, 0, 1);
  r.get("sim.water.current_mps", &w.current_mps, 0, 1);
  r.get("sim.water.current_heading_deg", &w.current_heading_deg, -360, 360);
  r.get("sim.water.bubbles_per_litre", &w.bubbles_per_litre, 0, 1e4);
  r.get("sim.water.bubble_diameter_m", &w.bubble_diameter_m, 1e-4, 0.02);
  r.get("sim.water.bubble_rise_mps", &w.bubble_rise_mps, 0, 2);
  r.get("sim.water.bubble_reflectivity", &w.bubble_reflectivity, 0, 10);
  r.get("sim.water.bubble_shadow", &w.bubble_shadow, 0, 1);
  r.get("sim.water.fish", &w.fish, 0, 8);
  r.get("sim.water.fish_length_m", &w.fish_length_m, 1e-3, 0.3);
  r.get("sim.water.fish_speed_mps", &w.fish_speed_mps, 0, 2);
  r.get("sim.water.fish_height_m", &w.fish_height_m, 0, 1);
  r.get("sim.water.fish_path_radius_m", &w.fish_path_radius_m, 0, 1);
  r.get("sim.water.fish_reflectivity", &w.fish_reflectivity, 0, 10);
  r.get("sim.water.fish_shadow", &w.fish_shadow, 0, 1);

  r.get("sim.pose_noise.position_sigma_m", &s->pose_noise.position_sigma_m, 0, 0.01);
  r.get("sim.pose_noise.rotation_sigma_rad", &s->pose_noise.rotation_sigma_rad, 0, 0.1);
  r.get("sim.pose_noise.stamp_jitter_s", &s->pose_noise.stamp_jitter_s, 0, 0.1);

  if (const std::string e = s->validate(); !e.empty()) r.error("sim", e);
}

}  // namespace echosight
