#include "pipeline/eval/accuracy_benchmark.h"

#include <fcntl.h>
#include <spawn.h>
#include <sys/wait.h>
#include <toml++/toml.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <stdexcept>

#include "pipeline/config/config.h"
#include "pipeline/eval/error_figure.h"
#include "pipeline/eval/ply_points.h"
#include "pipeline/output/json_writer.h"
#include "pipeline/sim/simulation.h"

extern char** environ;

namespace echosight {

const std::vector<AccuracyScene>& accuracy_scenes() {
  // Quick-mode thresholds: the figures of `echosight-accuracy --quick` on each scene (see
  // docs/accuracy.md) with a margin, so a regression fails CI and noise does not.
  static const std::vector<AccuracyScene> scenes = {
      {"clean", "clear water (no talc), default grid + tilted sweeps", 0.30, 0.95, true},
      {"turbid", "the default scene: talc turbidity, grid + tilted sweeps (targets apply here)",
       0.30, 0.95, true},
      {"buried",
       "the airplane sunk 7 mm into the gravel (engines, wing roots, fuselage bottom buried)", 0.30,
       0.95, true},
      {"tilt_only", "tilted sweeps only (+-25 deg), no level grid", 0.30, 0.95, true},
      {"fast_offset", "fast sweep (60 mm/s) with an unknown 50 ms video delay left uncorrected",
       0.80, 0.90, true},
      {"fast_offset_calibrated",
       "fast_offset with sync.time_offset_s = -0.050 (the temporal calibration's value)", 0.30,
       0.95, true},
      {"freehand", "freehand-like wander of position and orientation (seeded)", 0.30, 0.95, true},
      {"eseries_drops", "500 Hz poses (e-Series), 3 % dropped frames in bursts of ~3", 0.30, 0.95,
       true},
      {"tuning", "echo filter tuning scene: seed 11, airplane moved and turned, the ship added",
       0.30, 0.95, false},
      // Issue 22: what floats in the water, scanned with the turbid-water profile (in the scene
      // files), held to the outlier target (<= 0.5 % more than 5 mm off). Quick figures
      // 2026-12-24 (the persistence cue on): particles mean 0.127 mm, completeness 0.972,
      // outliers 0.00 %; particles_bubbles_fish 0.126 mm, 0.973, 0.00 %; tuning_water 0.148 mm,
      // 0.981, 0.00 % (without the persistence cue 0.19 / 0.52 / 0.62 mm, the fish's outliers
      // 1.66 % and 1.52 %; without the evidence map 3.92 / 8.05 / 7.27 mm).
      {"particles", "turbid water: a few dozen particle echoes per frame in front of the surfaces",
       0.30, 0.95, true, 0.005},
      {"particles_bubbles_fish",
       "particles, rising bubbles and two fish circling over the airplane", 0.30, 0.95, true,
       0.005},
      {"tuning_water", "evidence map tuning scene: 'tuning' in the water of particles_bubbles_fish",
       0.30, 0.95, false, 0.005},
      // Issue 22 item 5: the airplane goes after the first pass; the later passes must carve
      // what the first one put in the map. Quick: mean 4.49 mm, completeness 0.889 (two short
      // tilted passes after it: most of the airplane is still there); full size 0.235 mm, 0.998.
      {"changing", "the airplane taken out after the first pass: the map must forget it", 5.0, 0.85,
       true},
      // The validation twin of 'freehand', for the carving keys (docs/accuracy.md).
      {"tuning_freehand", "carving tuning scene: 'tuning' scanned by the freehand-like wander",
       0.30, 0.95, false},
      // Its validation twin, for settings that forget (docs/accuracy.md): quick 1.44 mm, 0.966.
      {"tuning_changing",
       "forgetting tuning scene: 'tuning' with the airplane taken out after the first pass", 1.8,
       0.95, false},
  };
  return scenes;
}

const AccuracyScene* find_accuracy_scene(const std::string& name) {
  for (const AccuracyScene& s : accuracy_scenes())
    if (s.name == name) return &s;
  return nullptr;
}

namespace {

toml::table& subtable(toml::table& t, const char* key) {
  if (!t.contains(key)) t.insert(key, toml::table{});
  toml::table* s = t[key].as_table();
  if (!s) throw std::runtime_error(std::string("scene config: '") + key + "' is not a table");
  return *s;
}

void make_quick(toml::table& cfg) {
  toml::table& tr = subtable(subtable(cfg, "sim"), "trajectory");
  const double scale = tr["pass_length_scale"].value_or(1.0);
  tr.insert_or_assign("pass_length_scale", std::min(scale, 0.25));
  tr.insert_or_assign("grid_passes", std::min<std::int64_t>(tr["grid_passes"].value_or(3), 1));
  tr.insert_or_assign("passes_per_tilt", 1);
  tr.insert_or_assign("freehand_duration_s", 12.0);
  tr.insert_or_assign("vertical_duration_s", 6.0);
}

void apply_override(toml::table& cfg, const std::string& kv) {
  const std::size_t eq = kv.find('=');
  if (eq == std::string::npos || eq == 0)
    throw std::runtime_error("--set '" + kv + "': expected section.key=value");
  const std::string path = kv.substr(0, eq), value = kv.substr(eq + 1);
  toml::table parsed;
  try {
    parsed = toml::parse("v = " + value);
  } catch (const toml::parse_error& e) {
    throw std::runtime_error("--set '" + kv + "': bad value: " + std::string(e.description()));
  }
  toml::table* t = &cfg;
  std::size_t a = 0;
  for (std::size_t dot; (dot = path.find('.', a)) != std::string::npos; a = dot + 1)
    t = &subtable(*t, path.substr(a, dot - a).c_str());
  const std::string key = path.substr(a);
  parsed.get("v")->visit([&](auto&& node) { t->insert_or_assign(key, node); });
}

int run_process(const std::vector<std::string>& args, const std::string& log_path) {
  posix_spawn_file_actions_t fa;
  posix_spawn_file_actions_init(&fa);
  posix_spawn_file_actions_addopen(&fa, 1, log_path.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  posix_spawn_file_actions_adddup2(&fa, 1, 2);
  std::vector<char*> argv;
  for (const std::string& a : args) argv.push_back(const_cast<char*>(a.c_str()));
  argv.push_back(nullptr);
  pid_t pid = 0;
  const int rc = posix_spawn(&pid, argv[0], &fa, nullptr, argv.data(), environ);
  posix_spawn_file_actions_destroy(&fa);
  if (rc != 0) throw std::runtime_error(args[0] + ": cannot start: " + std::strerror(rc));
  int status = 0;
  while (waitpid(pid, &status, 0) < 0 && errno == EINTR) {
  }
  return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
}

void write_group(JsonWriter& j, const AccuracyMetrics& m) {
  j.value("accuracy_mean_mm", m.accuracy_mean_mm);
  j.value("accuracy_p95_mm", m.accuracy_p95_mm);
  j.value("accuracy_median_mm", m.accuracy_median_mm);
  j.value("completeness_2mm", m.completeness_tau);
  j.value("precision_2mm", m.precision_tau);
  j.value("chamfer_l1_mm", m.chamfer_l1_mm);
  j.value("fscore_2mm", m.fscore_tau);
  j.value("outliers_5mm", m.outliers);
  j.value("cloud_points", m.cloud_points);
  j.value("truth_points", m.truth_points);
}

}  // namespace

std::string accuracy_json(const std::string& scene, bool quick, double tau_m,
                          const AccuracyReport& r) {
  JsonWriter j;
  j.begin_object();
  j.value("schema", "echosight.accuracy/1");
  j.value("scene", scene);
  j.value("quick", quick);
  j.value("tau_mm", tau_m * 1e3);
  write_group(j, r.all);
  j.begin_object("objects");
  for (const auto& [name, m] : r.groups) {
    j.begin_object(name.c_str());
    write_group(j, m);
    j.end_object();
  }
  j.end_object();
  j.end_object();
  return j.str();
}

AccuracyRun run_accuracy_scene(const AccuracyScene& scene, const AccuracyRunOptions& o) {
  namespace fs = std::filesystem;
  const std::string src = o.scenes_dir + "/" + scene.name + ".toml";
  toml::table cfg;
  try {
    cfg = toml::parse_file(src);
  } catch (const toml::parse_error& e) {
    throw std::runtime_error(src + ": " + std::string(e.description()));
  }
  if (o.quick) make_quick(cfg);
  // The benchmark scores the cloud: segmentation and completion (on by default since issue
  // #23) change nothing in it and would only share the cores with the run; --set
  // inference.enabled=true puts them back.
  if (!cfg.at_path("inference.enabled")) {
    if (!cfg.contains("inference")) cfg.insert("inference", toml::table{});
    cfg["inference"].as_table()->insert_or_assign("enabled", false);
  }
  for (const std::string& kv : o.overrides) apply_override(cfg, kv);
  fs::create_directories(o.out_dir);
  const std::string config_path = o.out_dir + "/config.toml";
  {
    std::ofstream f(config_path);
    f << "# Generated by echosight-accuracy from " << src << (o.quick ? " (--quick)" : "") << "\n"
      << cfg << "\n";
    if (!f) throw std::runtime_error(config_path + ": cannot write");
  }
  // The same config as the daemon will see: the truth is rebuilt from it.
  const ConfigResult cr = load_config(config_path);
  if (!cr.errors.empty()) throw std::runtime_error(config_path + ": " + cr.errors.front());
  if (cr.config.frames.source != "sim")
    throw std::runtime_error(src + ": frames.source must be sim (the benchmark needs the truth)");

  const std::string run_dir = o.out_dir + "/run", log = o.out_dir + "/daemon.log";
  const auto t0 = std::chrono::steady_clock::now();
  const int rc = run_process({o.echosightd, "--config", config_path, "--out", run_dir, "--fast",
                              "--no-realtime", "--quiet"},
                             log);
  AccuracyRun run;
  run.daemon_wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  if (rc != 0)
    throw std::runtime_error(o.echosightd + " exited with " + std::to_string(rc) + " (see " + log +
                             ")");

  const std::vector<TruthPoint> cloud_pts = read_ply_points(run_dir + "/cloud.ply");
  const std::vector<TruthPoint> visible = read_ply_points(run_dir + "/truth_visible.ply");
  const auto sim = Simulation::create(sim_config_for(cr.config));
  EvalCloud cloud;
  cloud.points.reserve(cloud_pts.size());
  for (const TruthPoint& p : cloud_pts) {
    cloud.points.push_back(p.position);
    cloud.distance_to_truth_m.push_back(sim->scene().distance(p.position));
    cloud.label.push_back(sim->scene().label_at(p.position));
  }
  AccuracyOptions ao;
  ao.tau_m = o.tau_m;
  run.report = evaluate_accuracy(cloud, visible, ao);

  run.metrics_path = o.out_dir + "/metrics.json";
  {
    std::ofstream f(run.metrics_path);
    f << accuracy_json(scene.name, o.quick, o.tau_m, run.report);
    if (!f) throw std::runtime_error(run.metrics_path + ": cannot write");
  }
  char title[256];
  const AccuracyMetrics& m = run.report.all;
  std::snprintf(title, sizeof title,
                "echosight accuracy, scene '%s'%s: mean %.2f mm, p95 %.2f mm, completeness %.1f %%"
                " @ %.0f mm, F %.3f",
                scene.name.c_str(), o.quick ? " (quick)" : "", m.accuracy_mean_mm,
                m.accuracy_p95_mm, 100 * m.completeness_tau, o.tau_m * 1e3, m.fscore_tau);
  run.figure_path = o.out_dir + "/accuracy.png";
  write_error_figure(run.figure_path, title, cloud, visible, o.tau_m);
  return run;
}

}  // namespace echosight
