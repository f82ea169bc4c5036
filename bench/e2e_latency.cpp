// echosight_bench_e2e: end-to-end latency of the real pipeline on the simulator at 60 frames/s.
// Runs Pipeline (pipeline/graph/pipeline.h) with the daemon's default config and the simulator as
// both sources (make_sources), a short scan (quick_sim_config) rendered at 60 frames/s with
// real-time pacing, the daemon's table of pinned SCHED_FIFO threads (with the daemon's fallback
// when not permitted), for --duration seconds or to the end of the scan. Reads the voxel hash
// stage's end-to-end histogram: from the moment a frame and its bracketing poses were both
// available (the synchronizer's t_ready) to the frame's points being in the hash.
// Writes e2e_latency_p50 / _p99 / _max (ms; target: p99 at most 1 ms).
// Carving (issue #22): by default the scan runs twice in the same process, first with
// voxel.occupancy.enabled = false (the anchor `carving_off`), then with the daemon's default
// (carving on: ours); --carving on / off runs one of them alone. The latency ends when the
// frame's points are in the hash, before that frame's carving: carving shows in it only as the
// wait of the frames behind a slow one, which is what the comparison is for.
#include <chrono>
#include <cinttypes>
#include <cstdio>
#include <optional>
#include <thread>

#include "bench/bench_common.h"
#include "pipeline/apps/source_factory.h"
#include "pipeline/cli/cli_app.h"
#include "pipeline/config/config.h"
#include "pipeline/graph/pipeline.h"
#include "pipeline/runtime/clock.h"
#include "pipeline/runtime/thread_spec.h"

using namespace echosight;
using namespace echosight::bench;

namespace {

// One run's figures, read after the pipeline was joined.
struct E2eRun {
  bool carving = false;
  double wall_s = 0;
  std::uint64_t expected = 0;
  Pipeline::FrameTotals totals;
  std::uint64_t points = 0;
  std::uint64_t samples = 0;
  double p50_ms = 0, p99_ms = 0, max_ms = 0, mean_ms = 0;
  CarveCounts carve;
  std::uint64_t carve_samples = 0;
  double carve_p50_ms = 0, carve_p99_ms = 0, carve_max_ms = 0;
  std::vector<std::string> warnings;
  std::string memory_warning;
};

// Runs the scan once through the real pipeline; nullopt (after saying why) when it cannot.
std::optional<E2eRun> run_pipeline(Config cfg, bool carving, bool realtime, double duration) {
  cfg.voxel.occupancy.enabled = carving;
  E2eRun r;
  r.carving = carving;
  std::unique_ptr<Pipeline> pipeline;
  try {
    Sources sources = make_sources(cfg);
    if (sources.frames->frame_count()) r.expected = *sources.frames->frame_count();
    pipeline = std::make_unique<Pipeline>(cfg, std::move(sources.frames), std::move(sources.poses),
                                          /*pace=*/true, realtime);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "echosight_bench_e2e: %s\n", e.what());
    return std::nullopt;
  }
  if (realtime && cfg.run.lock_memory) r.memory_warning = lock_memory();

  const TimeNs t_start = monotonic_ns();
  pipeline->start();
  while (!pipeline->finished()) {
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
    if (seconds_from_ns(monotonic_ns() - t_start) >= duration) pipeline->request_stop();
  }
  pipeline->join();
  r.wall_s = seconds_from_ns(monotonic_ns() - t_start);

  VoxelHashStage& hs = pipeline->hash_stage();
  const LatencyHistogram& e2e = hs.end_to_end;
  r.totals = pipeline->frame_totals();
  r.warnings = pipeline->thread_warnings();
  r.points = hs.points_inserted();
  r.samples = e2e.count();
  r.p50_ms = e2e.percentile_ns(0.5) / 1e6;
  r.p99_ms = e2e.percentile_ns(0.99) / 1e6;
  r.max_ms = e2e.max_ns() / 1e6;
  r.mean_ms = e2e.mean_ns() / 1e6;
  r.carve = hs.carve_counts();
  r.carve_samples = hs.carve_time.count();
  r.carve_p50_ms = hs.carve_time.percentile_ns(0.5) / 1e6;
  r.carve_p99_ms = hs.carve_time.percentile_ns(0.99) / 1e6;
  r.carve_max_ms = hs.carve_time.max_ns() / 1e6;
  std::fprintf(stderr,
               "echosight_bench_e2e: carving %s: %.1f s, frames %" PRIu64 "/%" PRIu64
               " used %" PRIu64 " dropped %" PRIu64 ", points %" PRIu64 ", e2e n=%" PRIu64
               " p50 %.3f ms p99 %.3f ms max %.3f ms",
               carving ? "on" : "off", r.wall_s, r.totals.in, r.expected, r.totals.used,
               r.totals.dropped, r.points, r.samples, r.p50_ms, r.p99_ms, r.max_ms);
  if (carving)
    std::fprintf(stderr,
                 "; carving: %" PRIu64 " rays, %" PRIu64 " voxel visits, %" PRIu64
                 " misses, per batch p50 %.3f ms p99 %.3f ms max %.3f ms",
                 r.carve.rays, r.carve.voxels_visited, r.carve.voxel_updates, r.carve_p50_ms,
                 r.carve_p99_ms, r.carve_max_ms);
  std::fprintf(stderr, "\n");
  for (const std::string& w : r.warnings)
    std::fprintf(stderr, "echosight_bench_e2e: thread: %s\n", w.c_str());
  if (!r.memory_warning.empty())
    std::fprintf(stderr, "echosight_bench_e2e: mlockall: %s\n", r.memory_warning.c_str());
  if (r.samples == 0) {
    std::fprintf(stderr, "echosight_bench_e2e: no frame reached the hash\n");
    return std::nullopt;
  }
  return r;
}

}  // namespace

int main(int argc, char** argv) {
  cli::App app{
      "echosight_bench_e2e: end-to-end latency (frame and poses available -> points in the hash) "
      "of the\n"
      "real pipeline on the simulator at 60 frames/s, real-time pacing, with the evidence map's "
      "carving\n"
      "off (anchor) and on (ours) in the same run. Writes DIR/e2e_latency_*.json."};
  std::string out_dir;
  double duration = 15.0, fps = 60.0;
  bool no_realtime = false;
  long long seed = 1;
  std::string carving = "both";
  app.add_option("--out", out_dir, "write DIR/e2e_latency_{p50,p99,max}.json (created if missing)");
  app.add_option("--duration", duration,
                 "seconds to run each pass at most (the quick scan lasts ~12 s)")
      ->capture_default_str()
      ->check(cli::Range(1.0, 600.0));
  app.add_option("--fps", fps, "simulated frame rate")
      ->capture_default_str()
      ->check(cli::Range(1.0, 1000.0));
  app.add_option("--seed", seed, "simulator seed")
      ->capture_default_str()
      ->check(cli::NonNegativeNumber);
  app.add_option("--carving", carving,
                 "both: carving off (anchor carving_off) then on (ours); on / off: that pass alone "
                 "(ours)")
      ->capture_default_str()
      ->check(cli::IsMember({"both", "on", "off"}));
  app.add_flag("--no-realtime", no_realtime, "do not ask for SCHED_FIFO or mlockall");
  ECHOSIGHT_CLI_PARSE(app, argc, argv);

  ConfigResult cr = load_config("");
  if (!cr.errors.empty()) {
    std::fprintf(stderr, "echosight_bench_e2e: default config invalid: %s\n", cr.errors[0].c_str());
    return 1;
  }
  Config& cfg = cr.config;
  cfg.frames.source = "sim";
  cfg.poses.source = "sim";
  cfg.sim = quick_sim_config();
  cfg.sim.seed = static_cast<std::uint64_t>(seed);
  cfg.sim.fps = fps;
  cfg.run.realtime_playback = true;
  cfg.run.progress = false;
  const bool realtime = !no_realtime;

  // The anchor first, so a machine warming up (page cache, CPU frequency) favours it, not us.
  std::optional<E2eRun> off, on;
  if (carving != "on" && !(off = run_pipeline(cfg, false, realtime, duration))) return 1;
  if (carving != "off" && !(on = run_pipeline(cfg, true, realtime, duration))) return 1;
  const E2eRun& ours = on ? *on : *off;

  std::string thread_notes = "[";
  for (std::size_t i = 0; i < ours.warnings.size(); ++i)
    thread_notes += (i ? ", " : "") + json_string(ours.warnings[i]);
  thread_notes += "]";
  std::string thread_table;
  for (const std::string& name : kStageThreadNames) {
    const ThreadSpec& ts = cfg.threads.at(name);
    thread_table += (thread_table.empty() ? "" : ", ") + name + " cpu " + std::to_string(ts.core) +
                    (ts.realtime && realtime ? " fifo " + std::to_string(ts.priority) : " other");
  }
  const E2eRun& t = ours;
  std::vector<std::pair<std::string, std::string>> details = {
      {"fps", json_number(fps)},
      {"scan", json_string("quick_sim_config, seed " + std::to_string(seed))},
      {"carving", json_string(ours.carving ? "on (voxel.occupancy.enabled = true)"
                                           : "off (voxel.occupancy.enabled = false)")},
      {"wall_s", json_number(t.wall_s)},
      {"frames_in", std::to_string(t.totals.in)},
      {"frames_expected", std::to_string(t.expected)},
      {"frames_used", std::to_string(t.totals.used)},
      {"frames_dropped", std::to_string(t.totals.dropped)},
      {"frames_per_second_achieved", json_number(static_cast<double>(t.totals.in) / t.wall_s)},
      {"points_inserted", std::to_string(t.points)},
      {"latency_samples", std::to_string(t.samples)},
      {"mean_ms", json_number(t.mean_ms)},
      {"realtime_requested", realtime ? "true" : "false"},
      {"threads", json_string(thread_table)},
      {"all_thread_settings_granted", t.warnings.empty() ? "true" : "false"},
      {"thread_warnings", thread_notes},
      {"histogram", json_string("log-linear, percentiles are bucket upper edges (within 6.25%)")},
  };
  if (ours.carving) {
    details.emplace_back("carve_rays", std::to_string(t.carve.rays));
    details.emplace_back("carve_voxel_visits", std::to_string(t.carve.voxels_visited));
    details.emplace_back("carve_misses_applied", std::to_string(t.carve.voxel_updates));
    details.emplace_back("carve_rays_clipped", std::to_string(t.carve.rays_clipped));
    details.emplace_back("carve_batches", std::to_string(t.carve_samples));
    details.emplace_back("carve_ms_per_batch_p50", json_number(t.carve_p50_ms));
    details.emplace_back("carve_ms_per_batch_p99", json_number(t.carve_p99_ms));
    details.emplace_back("carve_ms_per_batch_max", json_number(t.carve_max_ms));
  }
  if (off && on) {
    details.emplace_back("carving_off_frames_used", std::to_string(off->totals.used));
    details.emplace_back("carving_off_frames_dropped", std::to_string(off->totals.dropped));
    details.emplace_back("carving_off_latency_samples", std::to_string(off->samples));
    details.emplace_back("carving_off_mean_ms", json_number(off->mean_ms));
    details.emplace_back(
        "anchor", json_string("carving_off: the same scan through the same pipeline with "
                              "voxel.occupancy.enabled = false, run just before in this process"));
  }
  struct Stat {
    const char* name;
    const char* what;
    double E2eRun::*ms;
  };
  const Stat stats[] = {
      {"e2e_latency_p50", "median", &E2eRun::p50_ms},
      {"e2e_latency_p99", "99th percentile", &E2eRun::p99_ms},
      {"e2e_latency_max", "maximum", &E2eRun::max_ms},
  };
  try {
    for (const Stat& s : stats) {
      Comparison c = make_comparison(s.name, "ms", "lower", ours.*s.ms);
      c.description =
          std::string(s.what) +
          " end-to-end latency, frame and bracketing poses available -> points in the hash, "
          "real pipeline on the simulator at " +
          json_number(fps) + " frames/s, carving " + (ours.carving ? "on" : "off");
      if (off && on) c.anchors.emplace_back("carving_off", (*off).*s.ms);
      if (std::string(s.name) == "e2e_latency_p99")
        c.targets.push_back({"end-to-end p99 at most 1 ms", "", 1.0});
      c.details = details;
      write_comparison(out_dir, c);
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "echosight_bench_e2e: %s\n", e.what());
    return 1;
  }
  return 0;
}
