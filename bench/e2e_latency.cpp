// echosight_bench_e2e: end-to-end latency of the real pipeline on the simulator at 60 frames/s.
// Runs Pipeline (pipeline/graph/pipeline.h) with the daemon's default config and the simulator as
// both sources (make_sources), a short scan (quick_sim_config) rendered at 60 frames/s with
// real-time pacing, the daemon's table of pinned SCHED_FIFO threads (with the daemon's fallback
// when not permitted), for --duration seconds or to the end of the scan. Reads the voxel hash
// stage's end-to-end histogram: from the moment a frame and its bracketing poses were both
// available (the synchronizer's t_ready) to the frame's points being in the hash.
// Writes e2e_latency_p50 / _p99 / _max (ms; target: p99 at most 1 ms).
#include <CLI/CLI.hpp>
#include <chrono>
#include <cinttypes>
#include <cstdio>
#include <thread>

#include "bench/bench_common.h"
#include "pipeline/apps/source_factory.h"
#include "pipeline/config/config.h"
#include "pipeline/graph/pipeline.h"
#include "pipeline/runtime/clock.h"
#include "pipeline/runtime/thread_spec.h"

using namespace echosight;
using namespace echosight::bench;

int main(int argc, char** argv) {
  CLI::App app{
      "echosight_bench_e2e: end-to-end latency (frame and poses available -> points in the hash) "
      "of the\n"
      "real pipeline on the simulator at 60 frames/s, real-time pacing. Writes "
      "DIR/e2e_latency_*.json."};
  std::string out_dir;
  double duration = 15.0, fps = 60.0;
  bool no_realtime = false;
  long long seed = 1;
  app.add_option("--out", out_dir, "write DIR/e2e_latency_{p50,p99,max}.json (created if missing)");
  app.add_option("--duration", duration, "seconds to run at most (the quick scan lasts ~12 s)")
      ->capture_default_str()
      ->check(CLI::Range(1.0, 600.0));
  app.add_option("--fps", fps, "simulated frame rate")
      ->capture_default_str()
      ->check(CLI::Range(1.0, 1000.0));
  app.add_option("--seed", seed, "simulator seed")
      ->capture_default_str()
      ->check(CLI::NonNegativeNumber);
  app.add_flag("--no-realtime", no_realtime, "do not ask for SCHED_FIFO or mlockall");
  CLI11_PARSE(app, argc, argv);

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

  std::unique_ptr<Pipeline> pipeline;
  std::uint64_t expected = 0;
  try {
    Sources sources = make_sources(cfg);
    if (sources.frames->frame_count()) expected = *sources.frames->frame_count();
    pipeline = std::make_unique<Pipeline>(cfg, std::move(sources.frames), std::move(sources.poses),
                                          /*pace=*/true, realtime);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "echosight_bench_e2e: %s\n", e.what());
    return 1;
  }
  std::string memory_warning;
  if (realtime && cfg.run.lock_memory) memory_warning = lock_memory();

  const TimeNs t_start = monotonic_ns();
  pipeline->start();
  while (!pipeline->finished()) {
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
    if (seconds_from_ns(monotonic_ns() - t_start) >= duration) pipeline->request_stop();
  }
  pipeline->join();
  const double wall = seconds_from_ns(monotonic_ns() - t_start);

  const LatencyHistogram& e2e = pipeline->hash_stage().end_to_end;
  const Pipeline::FrameTotals t = pipeline->frame_totals();
  const std::vector<std::string> warnings = pipeline->thread_warnings();
  std::fprintf(stderr,
               "echosight_bench_e2e: %.1f s, frames %" PRIu64 "/%" PRIu64 " used %" PRIu64
               " dropped %" PRIu64 ", points %" PRIu64 ", e2e n=%" PRIu64
               " p50 %.3f ms p99 %.3f ms max %.3f ms\n",
               wall, t.in, expected, t.used, t.dropped, pipeline->hash_stage().points_inserted(),
               e2e.count(), e2e.percentile_ns(0.5) / 1e6, e2e.percentile_ns(0.99) / 1e6,
               e2e.max_ns() / 1e6);
  for (const std::string& w : warnings)
    std::fprintf(stderr, "echosight_bench_e2e: thread: %s\n", w.c_str());
  if (!memory_warning.empty())
    std::fprintf(stderr, "echosight_bench_e2e: mlockall: %s\n", memory_warning.c_str());
  if (e2e.count() == 0) {
    std::fprintf(stderr, "echosight_bench_e2e: no frame reached the hash\n");
    return 1;
  }

  std::string thread_notes = "[";
  for (std::size_t i = 0; i < warnings.size(); ++i)
    thread_notes += (i ? ", " : "") + json_string(warnings[i]);
  thread_notes += "]";
  std::string thread_table;
  for (const std::string& name : kStageThreadNames) {
    const ThreadSpec& ts = cfg.threads.at(name);
    thread_table += (thread_table.empty() ? "" : ", ") + name + " cpu " + std::to_string(ts.core) +
                    (ts.realtime && realtime ? " fifo " + std::to_string(ts.priority) : " other");
  }
  const std::vector<std::pair<std::string, std::string>> details = {
      {"fps", json_number(fps)},
      {"scan", json_string("quick_sim_config, seed " + std::to_string(seed))},
      {"wall_s", json_number(wall)},
      {"frames_in", std::to_string(t.in)},
      {"frames_expected", std::to_string(expected)},
      {"frames_used", std::to_string(t.used)},
      {"frames_dropped", std::to_string(t.dropped)},
      {"frames_per_second_achieved", json_number(static_cast<double>(t.in) / wall)},
      {"points_inserted", std::to_string(pipeline->hash_stage().points_inserted())},
      {"latency_samples", std::to_string(e2e.count())},
      {"mean_ms", json_number(e2e.mean_ns() / 1e6)},
      {"realtime_requested", realtime ? "true" : "false"},
      {"threads", json_string(thread_table)},
      {"all_thread_settings_granted", warnings.empty() ? "true" : "false"},
      {"thread_warnings", thread_notes},
      {"histogram", json_string("log-linear, percentiles are bucket upper edges (within 6.25%)")},
  };
  struct Stat {
    const char* name;
    const char* what;
    double ms;
  };
  const Stat stats[] = {
      {"e2e_latency_p50", "median", e2e.percentile_ns(0.5) / 1e6},
      {"e2e_latency_p99", "99th percentile", e2e.percentile_ns(0.99) / 1e6},
      {"e2e_latency_max", "maximum", e2e.max_ns() / 1e6},
  };
  try {
    for (const Stat& s : stats) {
      Comparison c = make_comparison(s.name, "ms", "lower", s.ms);
      c.description =
          std::string(s.what) +
          " end-to-end latency, frame and bracketing poses available -> points in the hash, "
          "real pipeline on the simulator at " +
          json_number(fps) + " frames/s";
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
