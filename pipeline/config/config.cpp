#include "pipeline/config/config.h"

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>

#include "pipeline/config/config_reader.h"
#include "pipeline/config/plus_config_xml.h"
#include "pipeline/config/sim_section.h"
#include "pipeline/geometry/angles.h"
#include "pipeline/geometry/calibration.h"
#include "pipeline/messages/echo_batch_msg.h"  // kMaxBeams
#include "pipeline/sources/rtde/rtde_address.h"

namespace echosight {

const std::vector<std::string> kStageThreadNames = {"grabber",     "pose_reader",    "synchronizer",
                                                    "echo_filter", "back_projector", "voxel_hash"};
const std::vector<std::string> kThreadNames = {
    "grabber",       "pose_reader",  "synchronizer", "echo_filter", "back_projector", "voxel_hash",
    "dds_publisher", "segmentation", "checkpoint",   "recorder",    "igtl",           "health"};

namespace {

// The default table of every thread the daemon starts (2 cores; docs/config.md gives the
// placement for 4 and more). The acquisition stages share core 0, alone. Core 1 holds the
// grabber (in the default run it executes the simulator's renderer), the DDS publisher and the
// budgeted inference worker. Downstream stages get the higher priorities so a burst drains
// instead of piling up; the pose reader is highest because a late pose stalls a frame. The
// publisher is SCHED_FIFO below every acquisition stage, so the per-frame stream preempts the
// worker (SCHED_OTHER) the moment a batch arrives instead of waiting out its time slice.
std::map<std::string, ThreadSpec> default_threads() {
  std::map<std::string, ThreadSpec> t;
  t["grabber"] = {"es-grabber", 1, true, 50};
  t["pose_reader"] = {"es-pose", 0, true, 70};
  t["synchronizer"] = {"es-sync", 0, true, 60};
  t["echo_filter"] = {"es-echo", 0, true, 55};
  t["back_projector"] = {"es-backproj", 0, true, 56};
  t["voxel_hash"] = {"es-hash", 0, true, 57};
  t["dds_publisher"] = {"es-dds", 1, true, 20};
  // Nice 19: on a busy core the worker takes what the rest leaves (a cycle that then runs over
  // its budget is counted), and anything that wakes preempts it at once.
  t["segmentation"] = {"es-seg", 1, false, 10, 19};
  // The checkpoint writer: file I/O, off the acquisition core, below everything but the worker.
  t["checkpoint"] = {"es-ckpt", 1, false, 10, 10};
  // The session recorder: compression and file I/O, beside the checkpoint writer; above the
  // worker, so a recording keeps up while inference runs.
  t["recorder"] = {"es-rec", 1, false, 10, 5};
  // The OpenIGTLink server: network output to 3D Slicer, beside the recorder.
  t["igtl"] = {"es-igtl", 1, false, 10, 5};
  // The live calibration health monitor: a few microseconds per frame, off the acquisition
  // core, below the outputs (a late figure costs nothing).
  t["health"] = {"es-health", 1, false, 10, 10};
  return t;
}

Eigen::Matrix4d matrix_from(const double* v) {
  Eigen::Matrix4d m;
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c) m(r, c) = v[r * 4 + c];
  return m;
}

std::string resolve(const std::string& base_dir, const std::string& p) {
  if (p.empty() || base_dir.empty() || std::filesystem::path(p).is_absolute() ||
      p.rfind("/dev/", 0) == 0)
    return p;
  return (std::filesystem::path(base_dir) / p).lexically_normal().string();
}

// The shipped weight file `name`: the first folder of $ECHOSIGHT_WEIGHTS_DIR, the installed
// share/echosight/weights beside the executable's bin/, and the source tree's inference/weights
// (a build tree's binaries) that holds it; "" when none does. *searched lists the folders.
std::string shipped_weights(const std::string& name, std::string* searched) {
  std::vector<std::filesystem::path> dirs;
  if (const char* e = std::getenv("ECHOSIGHT_WEIGHTS_DIR"); e && *e) dirs.emplace_back(e);
  std::error_code ec;
  const std::filesystem::path exe = std::filesystem::read_symlink("/proc/self/exe", ec);
  if (!ec) dirs.push_back(exe.parent_path().parent_path() / "share" / "echosight" / "weights");
#ifdef ECHOSIGHT_SOURCE_WEIGHTS_DIR
  dirs.emplace_back(ECHOSIGHT_SOURCE_WEIGHTS_DIR);
#endif
  for (const auto& d : dirs) {
    if (!searched->empty()) *searched += ", ";
    *searched += d.string();
    if (std::filesystem::is_regular_file(d / name, ec))
      return (d / name).lexically_normal().string();
  }
  return "";
}

// inference.weights / inference.completion.weights left empty with the stage enabled: the
// shipped file, or an error saying where it was looked for.
void default_weights(ConfigReader& r, const char* key, const char* name, std::string* weights) {
  std::string searched;
  *weights = shipped_weights(name, &searched);
  if (weights->empty())
    r.error(key, std::string("not set, and the shipped ") + name + " is in none of: " + searched +
                     " (set it, set ECHOSIGHT_WEIGHTS_DIR, or turn the stage off)");
}

void read_fan(ConfigReader& r, FanGeometry* f) {
  std::string kind = f->kind == FanGeometry::Kind::kConvex ? "convex" : "linear";
  r.get("fan.kind", &kind, {"convex", "linear"});
  f->kind = kind == "convex" ? FanGeometry::Kind::kConvex : FanGeometry::Kind::kLinear;
  double v[2];
  if (r.get_array("fan.image_size_px", v, 2)) {
    if (v[0] < 16 || v[1] < 16 || v[0] > 16384 || v[1] > 16384 || v[0] != std::floor(v[0]) ||
        v[1] != std::floor(v[1]))
      r.error("fan.image_size_px", "expected two whole numbers in [16, 16384]");
    else {
      f->image_width = static_cast<int>(v[0]);
      f->image_height = static_cast<int>(v[1]);
    }
  }
  if (r.get_array("fan.origin_px", v, 2)) {
    f->origin_x_px = v[0];
    f->origin_y_px = v[1];
  }
  r.get("fan.radius_start_px", &f->radius_start_px, 0, 1e5);
  r.get("fan.radius_stop_px", &f->radius_stop_px, 0, 1e5);
  if (r.get_array("fan.angles_deg", v, 2)) {
    f->angle_min_rad = v[0] * kDeg;
    f->angle_max_rad = v[1] * kDeg;
  }
  if (r.get_array("fan.linear_x_px", v, 2)) {
    f->linear_x_start_px = v[0];
    f->linear_x_stop_px = v[1];
  }
  if (r.get_array("fan.clip_origin_px", v, 2)) {
    f->clip_x = static_cast<int>(v[0]);
    f->clip_y = static_cast<int>(v[1]);
  }
  if (r.get_array("fan.clip_size_px", v, 2)) {
    f->clip_w = static_cast<int>(v[0]);
    f->clip_h = static_cast<int>(v[1]);
  }
  if (const std::string e = f->validate(); !e.empty()) r.error("fan", e);
}

void read_calibration(ConfigReader& r, Config* c, const std::string& dir) {
  double v[16];
  if (r.get_array("calibration.mm_per_px", v, 2)) {
    if (!(v[0] > 0 && v[1] > 0))
      r.error("calibration.mm_per_px", "spacing must be positive");
    else {
      c->mm_per_px[0] = v[0];
      c->mm_per_px[1] = v[1];
    }
  }
  c->image_to_probe = image_to_probe_from_fan(c->fan, c->mm_per_px[0], c->mm_per_px[1]);
  int given = 0;
  std::string plus_xml;
  r.get("calibration.plus_config", &plus_xml);
  if (!plus_xml.empty()) {
    ++given;
    try {
      const PlusConfigXml xml = PlusConfigXml::load(resolve(dir, plus_xml));
      Eigen::Matrix4d m = xml.transform("Image", "Probe");
      m.topRows<3>() *= 1e-3;  // PLUS writes mm
      c->image_to_probe.matrix() = m;
      c->image_to_probe_origin = "Image->Probe of " + plus_xml;
    } catch (const std::exception& e) {
      r.error("calibration.plus_config", e.what());
    }
  }
  if (r.get_array("calibration.image_to_probe_mm", v, 16)) {
    ++given;
    Eigen::Matrix4d m = matrix_from(v);
    m.topRows<3>() *= 1e-3;
    c->image_to_probe.matrix() = m;
    c->image_to_probe_origin = "calibration.image_to_probe_mm";
  }
  if (r.get_array("calibration.image_to_probe", v, 16)) {
    ++given;
    c->image_to_probe.matrix() = matrix_from(v);
    c->image_to_probe_origin = "calibration.image_to_probe";
  }
  if (given > 1)
    r.error("calibration", "give at most one of plus_config, image_to_probe_mm, image_to_probe");
  const Eigen::Matrix4d ip = c->image_to_probe.matrix();
  if (ip.row(3) != Eigen::RowVector4d(0, 0, 0, 1))
    r.error("calibration.image_to_probe", "last row must be 0 0 0 1");
  // Image x and y must map to two independent directions, or the image collapses to a line.
  const Eigen::Vector3d ix = ip.block<3, 1>(0, 0), iy = ip.block<3, 1>(0, 1);
  if (!(ix.cross(iy).norm() > 1e-12 * std::max(1e-300, ix.norm() * iy.norm())) || ix.norm() == 0 ||
      iy.norm() == 0)
    r.error("calibration.image_to_probe", "image x and y map to parallel or zero directions");

  if (r.get_array("calibration.probe_to_flange", v, 16)) {
    const Eigen::Matrix4d m = matrix_from(v);
    const Eigen::Matrix3d rot = m.topLeftCorner<3, 3>();
    if ((rot * rot.transpose() - Eigen::Matrix3d::Identity()).norm() > 1e-4 ||
        rot.determinant() < 0 || m.row(3) != Eigen::RowVector4d(0, 0, 0, 1))
      r.error("calibration.probe_to_flange",
              "not a rigid transform (rotation must be orthonormal, last row 0 0 0 1)");
    else
      c->probe_to_flange.matrix() = m;
  }
}

void read_thread(ConfigReader& r, const std::string& name, ThreadSpec* t) {
  const std::string k = "threads." + name + ".";
  r.get(k + "core", &t->core, -1, 1023);
  r.get(k + "realtime", &t->realtime);
  r.get(k + "priority", &t->priority, 1, 99);
  r.get(k + "nice", &t->nice, -20, 19);
}

void read_threads(ConfigReader& r, Config* c) {
  for (const std::string& name : kThreadNames) read_thread(r, name, &c->threads[name]);
}

// [record]: the session recording (pipeline/record/record_params.h).
void read_record(ConfigReader& r, RecordParams* p, const std::string& dir) {
  r.get("record.path", &p->path);
  if (!p->path.empty()) p->path = resolve(dir, p->path);
  r.get("record.compression", &p->compression, {"zstd", "none"});
  r.get("record.zstd_level", &p->zstd_level, 1, 19);
  r.get("record.chunk_mib", &p->chunk_mib, 0.0625, 256);
  r.get("record.flush_s", &p->flush_s, 0.01, 60);
  r.get("record.sync", &p->sync);
  r.get("record.frames", &p->frames);
  r.get("record.points", &p->points);
  r.get("record.scene_period_s", &p->scene_period_s, 0, 3600);
  r.get("record.status_period_s", &p->status_period_s, 0, 3600);
  r.get("record.frame_buffers", &p->frame_buffers, 2, 4096);
  r.get("record.pose_buffers", &p->pose_buffers, 16, 1 << 20);
  r.get("record.point_buffers", &p->point_buffers, 2, 4096);
  r.get("record.can_buffers", &p->can_buffers, 16, 1 << 20);
}

// [calib_health]: the live calibration health figure (pipeline/health/calib_health_params.h).
void read_calib_health(ConfigReader& r, CalibHealthParams* p) {
  r.get("calib_health.enabled", &p->enabled);
  r.get("calib_health.cell_m", &p->cell_m, 0.002, 1.0);
  r.get("calib_health.max_cells", &p->max_cells, 16, 1 << 20);
  r.get("calib_health.step_m", &p->step_m, 1e-4, 1.0);
  r.get("calib_health.turn_deg", &p->turn_deg, 5.0, 180.0);
  r.get("calib_health.max_pass_s", &p->max_pass_s, 0.0, 3600.0);
  r.get("calib_health.passes", &p->passes, 2, 32);
  r.get("calib_health.min_points", &p->min_points, 3, 1 << 20);
  r.get("calib_health.min_cells", &p->min_cells, 1, 1 << 20);
  r.get("calib_health.max_thickness_mm", &p->max_thickness_mm, 0.01, 1000.0);
  r.get("calib_health.trim", &p->trim, 0.0, 0.9);
  r.get("calib_health.baseline_mm", &p->baseline_mm, 0.0, 1000.0);
  r.get("calib_health.baseline_figures", &p->baseline_figures, 1, 1000);
  r.get("calib_health.floor_mm", &p->floor_mm, 0.0, 1000.0);
  r.get("calib_health.drift_ratio", &p->drift_ratio, 1.0, 1000.0);
  r.get("calib_health.tap_depth", &p->tap_depth, 2, 4096);
}

// [igtl]: the OpenIGTLink server (pipeline/igtl/igtl_params.h).
void read_igtl(ConfigReader& r, IgtlParams* p) {
  r.get("igtl.enabled", &p->enabled);
  r.get("igtl.bind", &p->bind);
  r.get("igtl.port", &p->port, 0, 65535);
  r.get("igtl.image_rate_hz", &p->image_rate_hz, 0, 1000);
  r.get("igtl.cloud_period_s", &p->cloud_period_s, 0, 3600);
  r.get("igtl.cloud_max_points", &p->cloud_max_points, 1, 10'000'000);
  r.get("igtl.max_clients", &p->max_clients, 1, 64);
  r.get("igtl.client_buffer_mib", &p->client_buffer_mib, 1, 1024);
  r.get("igtl.frame_buffers", &p->frame_buffers, 2, 256);
  r.get("igtl.image_name", &p->image_name);
  r.get("igtl.transform_name", &p->transform_name);
  r.get("igtl.cloud_name", &p->cloud_name);
  for (const std::string* n : {&p->image_name, &p->transform_name, &p->cloud_name})
    if (n->empty() || n->size() > 20)
      r.error("igtl",
              "device names must be 1..20 characters (OpenIGTLink's header field): \"" + *n + "\"");
}

void read_inference(ConfigReader& r, Config* c, const std::string& dir) {
  Config::Inference& i = c->inference;
  r.get("inference.enabled", &i.enabled);
  r.get("inference.weights", &i.weights);
  r.get("inference.cycle_period_s", &i.cycle_period_s, 0.001, 3600);
  r.get("inference.budget_s", &i.budget_s, 0.0001, 3600);
  r.get_array("inference.roi_min_m", i.roi_min_m, 3);
  r.get_array("inference.roi_max_m", i.roi_max_m, 3);
  r.get("inference.max_region_points", &i.max_region_points, 1, 1 << 24);
  r.get("inference.min_region_points", &i.min_region_points, 1, 1 << 24);
  r.get("inference.rotations", &i.rotations, 1, 64);
  i.weights = resolve(dir, i.weights);
  if (i.enabled && i.weights.empty())
    default_weights(r, "inference.weights", "pointnet_seg_cpu.esw", &i.weights);
  for (int a = 0; a < 3; ++a)
    if (i.roi_min_m[a] > i.roi_max_m[a])
      r.error("inference.roi_min_m", "each component must be <= inference.roi_max_m's");
  if (i.min_region_points > i.max_region_points)
    r.error("inference.min_region_points", "must be <= inference.max_region_points");
  Config::Inference::Completion& k = i.completion;
  r.get("inference.completion.enabled", &k.enabled);
  r.get("inference.completion.weights", &k.weights);
  r.get("inference.completion.budget_s", &k.budget_s, 0.0001, 3600);
  r.get("inference.completion.min_points", &k.min_points, 1, 1 << 24);
  r.get("inference.completion.max_input_points", &k.max_input_points, 1, 1 << 20);
  r.get("inference.completion.erosion", &k.erosion, 0, 16);
  r.get("inference.completion.sor_k", &k.sor_k, 0, 64);
  r.get("inference.completion.sor_sigma", &k.sor_sigma, 0, 100);
  r.get("inference.completion.on_ray", &k.on_ray);
  r.get("inference.completion.view_consistency", &k.view_consistency);
  r.get("inference.completion.keep_input", &k.keep_input);
  r.get("inference.completion.symmetry", &k.symmetry);
  r.get("inference.completion.symmetry_gap", &k.symmetry_gap, 0, 4);
  k.weights = resolve(dir, k.weights);
  // Completion is on by default; with segmentation off it is simply off (it completes the
  // object segmentation cuts out), unless the file turned it on itself.
  if (k.enabled && !i.enabled) {
    if (r.has("inference.completion.enabled"))
      r.error("inference.completion.enabled",
              "completion runs on the segmentation worker: needs inference.enabled = true");
    k.enabled = false;
  }
  if (k.enabled && k.weights.empty())
    default_weights(r, "inference.completion.weights", "mvpcc_cpu.esw", &k.weights);
}

void read_dds(ConfigReader& r, Config* c, const std::string& dir) {
  r.get("dds.enabled", &c->dds.enabled);
  r.get("dds.domain_id", &c->dds.domain_id, 0, 232);
  r.get("dds.scene_rate_hz", &c->dds.scene_rate_hz, 0, 100);
  r.get("dds.status_rate_hz", &c->dds.status_rate_hz, 0.01, 100);
  r.get("dds.frame_points_history", &c->dds.frame_points_history, 1, 100000);
  r.get("dds.tap_depth", &c->dds.tap_depth, 2, 4096);
  r.get("dds.match_wait_s", &c->dds.match_wait_s, 0, 600);
  r.get("dds.frame_trace", &c->dds.frame_trace);
  r.get("dds.security", &c->dds.security);
  r.get("dds.security_dir", &c->dds.security_dir);
  r.get("dds.security_identity", &c->dds.security_identity);
  c->dds.security_dir = resolve(dir, c->dds.security_dir);
  if (c->dds.security && c->dds.domain_id > 230)
    r.error("dds.domain_id",
            "DDS Security governance (scripts/dds-security-setup) covers domains 0..230");
  if (c->dds.security && c->dds.security_dir.empty())
    r.error("dds.security_dir",
            "dds.security = true needs the folder made by scripts/dds-security-setup");
}

}  // namespace

Config::Config() {
  const SimConfig s;
  fan = s.fan;
  mm_per_px[0] = kSimMmPerPx;
  mm_per_px[1] = kSimMmPerPx;
  image_to_probe = s.image_to_probe;
  probe_to_flange = s.probe_to_flange;
  echo.mm_per_px = mm_per_px[1];
  threads = default_threads();
}

double Config::range_mm_per_px() const {
  // Length in mm of one pixel step along image y through ImageToProbe (isotropic scan
  // conversion makes this the range scale along every beam).
  return image_to_probe.linear().col(1).norm() * 1e3;
}

SimConfig sim_config_for(const Config& config) {
  SimConfig s = config.sim;
  s.fan = config.fan;
  s.image_to_probe = config.image_to_probe;
  s.probe_to_flange = (config.sim.rig_probe_to_flange_set ? config.sim.rig_probe_to_flange
                                                          : config.probe_to_flange) *
                      config.sim.probe_to_flange_error;
  return s;
}

std::string set_rtde_pose_source(Config* c, const std::string& url) {
  std::string host, err;
  int port = 0;
  if (!parse_rtde_address(url, &host, &port, &err)) return err;
  c->poses.source = "rtde";
  c->poses.path = url;
  c->poses.rtde.host = host;
  c->poses.rtde.port = port;
  return "";
}

std::string set_pose_source_url(Config* c, const std::string& url) {
  if (url.rfind("candump:", 0) == 0) {
    if (url.size() == 8) return "candump:FILE needs a file";
    c->poses.source = "candump";
    c->poses.path = url.substr(8);
    return "";
  }
  if (url.rfind("can:", 0) == 0) {
    if (url.size() == 4) return "can:IFACE needs an interface (can0) or fd:N";
    c->poses.source = "can";
    c->poses.path = url.substr(4);
    return "";
  }
  return set_rtde_pose_source(c, url);
}

namespace {

// [voxel.occupancy] (docs/config.md): the evidence map's log-odds model and carving.
void read_occupancy(ConfigReader& r, OccupancyParams* o) {
  const auto get_f = [&r](const char* key, float* out, double lo, double hi) {
    double v = *out;
    r.get(key, &v, lo, hi);
    *out = static_cast<float>(v);
  };
  r.get("voxel.occupancy.enabled", &o->enabled);
  get_f("voxel.occupancy.hit", &o->hit, 1e-3, 10);
  get_f("voxel.occupancy.miss", &o->miss, -10, -1e-3);
  get_f("voxel.occupancy.clamp_min", &o->clamp_min, -20, 0);
  get_f("voxel.occupancy.clamp_max", &o->clamp_max, 1e-3, 20);
  get_f("voxel.occupancy.threshold", &o->threshold, -20, 20);
  r.get("voxel.occupancy.carve_margin_m", &o->carve_margin_m, 0, 0.1);
  r.get("voxel.occupancy.carve_radius_m", &o->carve_radius_m, 1e-5, 0.05);
  r.get("voxel.occupancy.max_ray_m", &o->max_ray_m, 1e-3, 100);
  r.get("voxel.occupancy.graze_run", &o->graze_run, 0, kMaxGrazeRun);
  r.get("voxel.occupancy.graze_recent_frames", &o->graze_recent_frames, 0, 1000000000);
  r.get("voxel.occupancy.min_cluster", &o->min_cluster, 1, 1000000);
  r.get("voxel.occupancy.min_persistent", &o->min_persistent, 0, 1000000);
  r.get("voxel.occupancy.persistent_frames", &o->persistent_frames, 1, 1000000);
  if (!(o->threshold > o->clamp_min && o->threshold <= o->clamp_max))
    r.error("voxel.occupancy.threshold",
            "must lie in (clamp_min, clamp_max]: otherwise every voxel or none is output");
}

}  // namespace

namespace {
ConfigResult read_config(const toml::table& root, const std::string& path, const std::string& dir);
}  // namespace

ConfigResult load_config(const std::string& path) {
  ConfigResult out;
  toml::table root;
  std::string dir;
  if (!path.empty()) {
    if (!std::filesystem::exists(path)) {
      out.errors.push_back(path + ": no such file");
      return out;
    }
    try {
      root = toml::parse_file(path);
    } catch (const toml::parse_error& e) {
      out.errors.push_back(path + ":" + std::to_string(e.source().begin.line) + ":" +
                           std::to_string(e.source().begin.column) +
                           ": TOML syntax: " + std::string(e.description()));
      return out;
    }
    dir = std::filesystem::path(path).parent_path().string();
  }
  return read_config(root, path, dir);
}

ConfigResult load_config_text(const std::string& text, const std::string& name,
                              const std::string& base_dir) {
  ConfigResult out;
  toml::table root;
  try {
    root = toml::parse(text, name);
  } catch (const toml::parse_error& e) {
    out.errors.push_back(name + ":" + std::to_string(e.source().begin.line) + ":" +
                         std::to_string(e.source().begin.column) +
                         ": TOML syntax: " + std::string(e.description()));
    return out;
  }
  return read_config(root, name, base_dir);
}

namespace {
ConfigResult read_config(const toml::table& root, const std::string& path, const std::string& dir) {
  ConfigResult out;
  Config& c = out.config;
  ConfigReader r(root, path.empty() ? "<defaults>" : path);

  r.get("run.realtime_playback", &c.run.realtime_playback);
  r.get("run.duration_s", &c.run.duration_s, 0, 1e7);
  r.get("run.lock_memory", &c.run.lock_memory);
  r.get("run.heap_reserve_mib", &c.run.heap_reserve_mib, 0, 4096);
  r.get("output.checkpoint_s", &c.output.checkpoint_s, 0, 86400);
  read_record(r, &c.record, dir);
  read_igtl(r, &c.igtl);
  read_calib_health(r, &c.calib_health);
  r.get("run.progress", &c.run.progress);

  r.get("frames.source", &c.frames.source, {"sim", "mha", "folder", "video", "mcap"});
  r.get("frames.path", &c.frames.path);
  r.get("frames.stream_reconnect_s", &c.frames.stream_reconnect_s, 0.01, 600);
  r.get("frames.stream_decoder", &c.frames.stream_decoder, {"y4m", "ffmpeg"});
  c.frames.path = resolve(dir, c.frames.path);
  if (c.frames.source != "sim" && c.frames.path.empty())
    r.error("frames.path", "frames.source = \"" + c.frames.source + "\" needs a path");

  r.get("poses.source", &c.poses.source, {"sim", "csv", "mha", "rtde", "can", "candump", "mcap"});
  r.get("poses.path", &c.poses.path);
  r.get("poses.mha_tool", &c.poses.mha_tool);
  r.get("poses.mha_reference", &c.poses.mha_reference);
  r.get("poses.rtde_frequency_hz", &c.poses.rtde.frequency_hz, 0, 1000);
  r.get("poses.rtde_stall_timeout_s", &c.poses.rtde.stall_timeout_s, 0.01, 60);
  r.get("poses.rtde_connect_timeout_s", &c.poses.rtde.connect_timeout_s, 0.01, 60);
  r.get("poses.can_stall_timeout_s", &c.poses.can_stall_timeout_s, 0.001, 60);
  r.get("poses.can_trigger_wait_s", &c.poses.can_trigger_wait_s, 0, 10);
  r.get("poses.can_startup_timeout_s", &c.poses.can_startup_timeout_s, 0.01, 60);
  r.get("poses.can_capture_latency_s", &c.poses.can_capture_latency_s, 0, 2);
  r.get("poses.can_bitrate", &c.poses.can_bitrate, 0, 1'000'000);
  r.get("poses.can_data_bitrate", &c.poses.can_data_bitrate, 0, 15'000'000);
  if (c.poses.source == "rtde") {
    if (const std::string e = set_rtde_pose_source(&c, c.poses.path); !e.empty())
      r.error("poses.path", e);
  } else if (c.poses.source == "can") {
    if (c.poses.path.empty())
      r.error("poses.path", "poses.source = \"can\" needs an interface (\"can0\") or \"fd:N\"");
  } else {
    c.poses.path = resolve(dir, c.poses.path);
  }
  if ((c.poses.source == "mha" || c.poses.source == "mcap") && c.poses.path.empty())
    c.poses.path = c.frames.path;
  if (c.poses.source == "mcap" && c.poses.path.empty())
    r.error("poses.path", "poses.source = \"mcap\" needs a recording");
  if (c.poses.source == "candump" && c.poses.path.empty())
    r.error("poses.path", "poses.source = \"candump\" needs a log file");
  if (c.poses.source == "csv" && c.poses.path.empty())
    r.error("poses.path", "poses.source = \"csv\" needs a path");
  // Simulated frames may meet live robot poses (the RTDE robot simulator plays the same scan);
  // simulated poses need simulated frames.
  if ((c.frames.source == "sim") != (c.poses.source == "sim") &&
      !(c.frames.source == "sim" &&
        (c.poses.source == "rtde" || c.poses.source == "can" || c.poses.source == "candump")))
    r.error(
        "poses.source",
        "the simulator provides frames and poses together: set both sources to \"sim\" or neither "
        "(or frames \"sim\" with poses \"rtde\", \"can\" or \"candump\" from the robot or bridge "
        "simulator)");

  read_fan(r, &c.fan);
  read_calibration(r, &c, dir);

  r.get("sync.time_offset_s", &c.sync.time_offset_s, -10, 10);
  r.get("sync.max_gap_s", &c.sync.max_gap_s, 1e-6, 10);
  r.get("sync.max_wait_s", &c.sync.max_wait_s, 0, 10);
  r.get("sync.overload_backlog", &c.sync.overload_backlog, 0, 1 << 20);
  r.get("sync.history", &c.sync.history, 2, 1 << 20);

  c.echo.mm_per_px = c.range_mm_per_px();
  r.get("echo.beams", &c.echo.beams, 1, kMaxBeams);
  r.get("echo.samples", &c.echo.samples, 8, 8192);
  r.get("echo.smooth_window", &c.echo.smooth_window, 1, 31);
  r.get("echo.tgc_db_per_cm", &c.echo.tgc_db_per_cm, -20, 20);
  r.get("echo.threshold_abs", &c.echo.threshold_abs, 0, 255);
  r.get("echo.noise_k", &c.echo.noise_k, 0, 100);
  r.get("echo.min_run", &c.echo.min_run, 1, 8192);
  r.get("echo.blank_near_mm", &c.echo.blank_near_mm, 0, 1000);
  r.get("echo.look_past_grey", &c.echo.look_past_grey, 0, 255);
  r.get("echo.look_past_max", &c.echo.look_past_max, 1, 16);
  if (const std::string e = c.echo.validate(); !e.empty()) r.error("echo", e);

  r.get("voxel.size_m", &c.voxel.size_m, 1e-5, 1.0);
  r.get("voxel.capacity", &c.voxel.capacity, 16, 1LL << 31);
  r.get("voxel.max_load_factor", &c.voxel.max_load_factor, 0.01, 0.95);
  read_occupancy(r, &c.voxel.occupancy);

  r.get("rings.frames", &c.rings.frames, 2, 4096);
  r.get("rings.poses", &c.rings.poses, 2, 1 << 20);
  r.get("rings.synced", &c.rings.synced, 2, 4096);
  r.get("rings.echoes", &c.rings.echoes, 2, 4096);
  r.get("rings.points", &c.rings.points, 2, 4096);

  read_threads(r, &c);
  read_dds(r, &c, dir);
  read_inference(r, &c, dir);
  r.get("service.stall_timeout_s", &c.service.stall_timeout_s, 0.05, 600);
  read_sim_section(r, &c.sim);

  out.errors = r.finish();
  return out;
}
}  // namespace

}  // namespace echosight
