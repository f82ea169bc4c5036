// echosight-calibrate: the time offset, the hand-eye transform and optionally the image scale
// from a sweep over a flat bottom (or any static scene seen from several directions), on any
// frame + pose source the daemon's config names (docs/calibration.md, issue #25).
//   echosight-calibrate                                 the simulator's calibration sweep
//   echosight-calibrate --config rig.toml --write calib.toml
//   echosight-calibrate --config rig.toml --check       is the configured calibration still good?
//   echosight-calibrate --config rig.toml --video-seq-file V.mha --tracker-seq-file T.mha
//                                                       PLUS's two-file form as the sources
// Exit status: 0 reliable (--check: consistent), 3 not reliable (names what is missing),
// 4 --check: recalibration would pay, 1 error, 2 usage.
#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>
#include <string>

#include "pipeline/apps/source_factory.h"
#include "pipeline/calib/calibration_report.h"
#include "pipeline/calib/surface_calibration.h"
#include "pipeline/calib/sweep_record.h"
#include "pipeline/cli/cli_app.h"
#include "pipeline/config/config.h"
#include "pipeline/geometry/angles.h"
#include "pipeline/sim/simulation.h"

using namespace echosight;

namespace {

// "time_offset,probe_to_flange,scale" -> which parameters to estimate; false on a bad name.
bool parse_params(const std::string& list, std::array<bool, kCalibParams>* on, std::string* bad) {
  on->fill(false);
  std::stringstream ss(list);
  std::string item;
  while (std::getline(ss, item, ',')) {
    if (item.empty()) continue;
    if (item == "probe_to_flange") {
      for (int k = kTx; k <= kRz; ++k) (*on)[static_cast<std::size_t>(k)] = true;
      continue;
    }
    if (item == "translation" || item == "rotation") {
      const int a = item == "translation" ? kTx : kRx;
      for (int k = a; k < a + 3; ++k) (*on)[static_cast<std::size_t>(k)] = true;
      continue;
    }
    bool found = false;
    for (int k = 0; k < kCalibParams; ++k)
      if (item == calib_param_name(k) || (k == kLogScale && item == "mm_per_px")) {
        (*on)[static_cast<std::size_t>(k)] = true;
        found = true;
      }
    if (!found) {
      *bad = item;
      return false;
    }
  }
  return true;
}

}  // namespace

int main(int argc, char** argv) {
  cli::App app{
      "echosight-calibrate: sync.time_offset_s, calibration.probe_to_flange (6 DoF) and "
      "optionally mm_per_px from a sweep over a flat bottom (or a static scene seen from "
      "several directions), on the frame and pose sources of an echosightd config (default: "
      "the simulator's calibration sweep, sim.preset = \"calibration\"). Exit status: 0 "
      "reliable, 3 not reliable (says what is missing), 4 --check: recalibration would pay, 1 "
      "error, 2 usage"};
  std::string config_path, write_path, params = "time_offset,probe_to_flange";
  std::string video_path, tracker_path;
  bool check = false, scale = false, quiet = false;
  double duration = 0, cell = 0, time_search = 0.2, max_thickness_mm = 0.3;
  int max_echoes = 48;
  app.add_option("--config", config_path,
                 "echosightd config: frames.source / poses.source, the rig (fan, calibration, "
                 "sync) to start from, and [sim] for the simulator (default: the built-in rig "
                 "on the calibration sweep)");
  auto* videof = app.add_option(
      "--video-seq-file", video_path,
      "PLUS's two-file form: the video buffer; sets frames.source = \"mha\", frames.path");
  auto* trackerf = app.add_option(
      "--tracker-seq-file", tracker_path,
      "PLUS's two-file form: the tracker buffer (DimSize 0 0 N); sets poses.source = \"mha\", "
      "poses.path (transform names: poses.mha_tool / poses.mha_reference)");
  videof->needs(trackerf);
  trackerf->needs(videof);
  app.add_option("--params", params,
                 "what to estimate, comma-separated: time_offset, probe_to_flange (= tx,ty,tz,"
                 "rx,ry,rz; or translation, rotation), scale (mm_per_px)")
      ->capture_default_str();
  app.add_flag("--scale", scale, "also estimate the image scale (mm_per_px)");
  app.add_option("--write", write_path,
                 "write the estimates as a TOML snippet for the rig config (only when reliable)");
  app.add_flag("--check", check,
               "report the surface thickness with the configured calibration and whether "
               "recalibration would pay (exit 4 when it would)");
  app.add_option("--duration", duration,
                 "record this many seconds of sweep (default: the whole source; live sources "
                 "60 s)")
      ->check(cli::NonNegativeNumber);
  app.add_option("--cell", cell,
                 "a plane per cell of this size (m) instead of one plane: a static scene that is "
                 "flat over each cell")
      ->check(cli::NonNegativeNumber);
  app.add_option("--max-thickness", max_thickness_mm,
                 "refuse the estimate when the surface is thicker than this after the fit (mm, "
                 "rms): the scene does not fit the model and would bias it")
      ->capture_default_str()
      ->check(cli::Range(0.01, 10.0));
  app.add_option("--time-search", time_search,
                 "search the time offset over the configured one +- this (s; 0: no search)")
      ->capture_default_str()
      ->check(cli::Range(0.0, 2.0));
  app.add_option("--max-echoes", max_echoes, "echoes kept per frame (evenly over the beams)")
      ->capture_default_str()
      ->check(cli::Range(8, 1024));
  app.add_flag("-q,--quiet", quiet, "no progress lines on stderr");
  ECHOSIGHT_CLI_PARSE(app, argc, argv);

  SurfaceCalibOptions opt;
  std::string bad;
  if (!parse_params(params, &opt.estimate, &bad)) {
    std::fprintf(stderr,
                 "echosight-calibrate: --params: unknown parameter \"%s\" (time_offset, "
                 "probe_to_flange, translation, rotation, tx, ty, tz, rx, ry, rz, scale)\n",
                 bad.c_str());
    return 2;
  }
  if (scale) opt.estimate[kLogScale] = true;
  opt.cell_m = cell;
  opt.time_search_s = time_search;
  opt.max_surface_rms_m = 1e-3 * max_thickness_mm;
  if (!quiet)
    opt.progress = [](const std::string& s) { std::fprintf(stderr, "fit: %s\n", s.c_str()); };
  try {
    Config cfg;
    if (!config_path.empty()) {
      const ConfigResult cr = load_config(config_path);
      if (!cr.errors.empty()) {
        for (const std::string& e : cr.errors)
          std::fprintf(stderr, "echosight-calibrate: %s: %s\n", config_path.c_str(), e.c_str());
        return 2;
      }
      cfg = cr.config;
    } else {
      cfg = load_config("").config;
      cfg.sim = calibration_sim_config();
    }
    if (!video_path.empty()) {
      cfg.frames.source = cfg.poses.source = "mha";
      cfg.frames.path = video_path;
      cfg.poses.path = tracker_path;
    }
    const auto t0 = std::chrono::steady_clock::now();
    Sources src = make_sources(cfg);
    std::printf("sources: frames %s, poses %s\n", src.frames->name(), src.poses->name());
    SweepRecordOptions ro;
    ro.duration_s = duration > 0 ? duration : (src.frames->is_live() ? 60.0 : 0.0);
    ro.max_echoes_per_frame = max_echoes;
    const std::optional<std::uint64_t> total = src.frames->frame_count();
    if (!quiet)
      ro.progress = [total](std::size_t n, double s) {
        if (total)
          std::fprintf(stderr, "reading: %zu / %llu frames, %.1f s of sweep\n", n,
                       static_cast<unsigned long long>(*total), s);
        else
          std::fprintf(stderr, "reading: %zu frames, %.1f s of sweep\n", n, s);
      };
    const SweepRecord rec = record_sweep(*src.frames, *src.poses, cfg.fan, cfg.echo, ro);
    const auto t1 = std::chrono::steady_clock::now();
    std::printf(
        "recorded: %zu frames (%.1f s of sweep, %llu rejected), %zu poses (%llu "
        "rejected)\n",
        rec.frames.size(), rec.frame_span_s(), static_cast<unsigned long long>(rec.frames_rejected),
        rec.poses.size(), static_cast<unsigned long long>(rec.poses_rejected));

    CalibPrior prior;
    prior.time_offset_s = cfg.sync.time_offset_s;
    prior.probe_to_flange = cfg.probe_to_flange;
    prior.image_to_probe = cfg.image_to_probe;
    const SurfaceCalibResult r = calibrate_from_surface(rec, prior, opt);
    const auto t2 = std::chrono::steady_clock::now();
    ReportContext ctx;
    ctx.derived_image_to_probe = cfg.image_to_probe_origin == Config().image_to_probe_origin;
    ctx.mm_per_px[0] = cfg.mm_per_px[0];
    ctx.mm_per_px[1] = cfg.mm_per_px[1];
    std::fputs(calibration_report(r, prior, ctx).c_str(), stdout);
    std::printf("time: reading %.1f s, fit %.1f s\n",
                std::chrono::duration<double>(t1 - t0).count(),
                std::chrono::duration<double>(t2 - t1).count());
    if (src.simulation) {
      // The simulator knows the truth: how far the estimate is from it.
      const Eigen::Isometry3d truth = src.simulation->rig().probe_to_flange;
      const double true_offset = -src.simulation->config().video_delay_s;
      const Eigen::Isometry3d e = truth.inverse() * r.probe_to_flange;
      const Eigen::Isometry3d e0 = truth.inverse() * prior.probe_to_flange;
      std::printf(
          "simulator truth: time offset error %.3f ms (configured %.3f ms), probe_to_flange "
          "error %.3f mm / %.3f deg (configured %.3f mm / %.3f deg)\n",
          1e3 * (r.time_offset_s - true_offset), 1e3 * (prior.time_offset_s - true_offset),
          1e3 * (r.probe_to_flange.translation() - truth.translation()).norm(),
          Eigen::AngleAxisd(e.linear()).angle() / kDeg,
          1e3 * (prior.probe_to_flange.translation() - truth.translation()).norm(),
          Eigen::AngleAxisd(e0.linear()).angle() / kDeg);
    }
    if (!r.reliable) {
      std::fprintf(stderr, "echosight-calibrate: NOT RELIABLE: %s\n", r.why.c_str());
      for (const std::string& a : r.advice)
        std::fprintf(stderr, "echosight-calibrate: to constrain %s\n", a.c_str());
      if (!write_path.empty())
        std::fprintf(stderr, "echosight-calibrate: %s not written\n", write_path.c_str());
      return 3;
    }
    if (!write_path.empty()) {
      std::ofstream f(write_path);
      f << calibration_snippet(r, ctx);
      if (!f) throw std::runtime_error(write_path + ": cannot write");
      std::printf("wrote %s\n", write_path.c_str());
    }
    if (check) {
      std::fputs(check_report(r, prior).c_str(), stdout);
      return recalibration_pays(r, prior) ? 4 : 0;
    }
    return 0;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "echosight-calibrate: %s\n", e.what());
    return 1;
  }
}
