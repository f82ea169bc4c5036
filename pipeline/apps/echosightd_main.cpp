// echosightd: the scanning computer's daemon. Frames + probe poses in, a live 3D point cloud out.
// `echosightd --out DIR` runs the built-in simulated tank scan; see --help and docs/.
#include <pthread.h>
#include <signal.h>
#include <unistd.h>

#include <atomic>
#include <cinttypes>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <thread>

#include "pipeline/apps/dds_output.h"
#include "pipeline/apps/igtl_output.h"
#include "pipeline/apps/object_outputs.h"
#include "pipeline/apps/record_output.h"
#include "pipeline/apps/run_outputs.h"
#include "pipeline/apps/segmentation_output.h"
#include "pipeline/apps/source_factory.h"
#include "pipeline/cli/cli_app.h"
#include "pipeline/config/config.h"
#include "pipeline/graph/pipeline.h"
#include "pipeline/output/checkpoint_writer.h"
#include "pipeline/output/map_checkpoint.h"
#include "pipeline/runtime/signal_routing.h"
#include "pipeline/runtime/thread_spec.h"
#include "pipeline/service/service_notifier.h"
#include "pipeline/tools/fan_detect.h"

using namespace echosight;

namespace {

void progress_line(const PipelineStatusMsg& s, double elapsed_s, bool tty) {
  char pct[32] = "";
  if (s.frames_expected)
    std::snprintf(
        pct, sizeof pct, "/%" PRIu64 " (%3.0f%%)", s.frames_expected,
        100.0 * static_cast<double>(s.frames_in) / static_cast<double>(s.frames_expected));
  std::fprintf(stderr,
               "%s[%6.1f s] frames %" PRIu64 "%s used %" PRIu64 " dropped %" PRIu64
               " | points %" PRIu64 " | e2e p99 %.2f ms%s",
               tty ? "\r" : "", elapsed_s, s.frames_in, pct, s.frames_used, s.frames_dropped,
               s.points_inserted, s.end_to_end_p99_us / 1e3, tty ? "   " : "\n");
  std::fflush(stderr);
}

// SIGHUP (systemctl reload): re-read the config file and apply the keys that can change while
// running - today inference.budget_s. A file with errors is reported and ignored.
void reload_config(const std::string& path, seg::SegmentationOutput* seg) {
  if (path.empty()) {
    std::fprintf(stderr, "echosightd: SIGHUP: no --config file to reload\n");
    return;
  }
  const ConfigResult r = load_config(path);
  if (!r.errors.empty()) {
    for (const auto& e : r.errors) std::fprintf(stderr, "echosightd: SIGHUP: %s\n", e.c_str());
    std::fprintf(stderr, "echosightd: SIGHUP: %s not applied\n", path.c_str());
    return;
  }
  if (seg) {
    const double before = seg->worker().budget_s();
    if (!seg->set_budget_s(r.config.inference.budget_s)) {
      std::fprintf(stderr,
                   "echosightd: SIGHUP: %s: the worker has not taken the last budgets "
                   "yet; not applied\n",
                   path.c_str());
      return;
    }
    const StageCounters& c = seg->worker().counters();
    std::fprintf(stderr,
                 "echosightd: SIGHUP: %s: inference.budget_s %g -> %g (after %llu cycles, %llu "
                 "published)\n",
                 path.c_str(), before, r.config.inference.budget_s,
                 static_cast<unsigned long long>(c.in()), static_cast<unsigned long long>(c.out()));
  } else {
    std::fprintf(stderr, "echosightd: SIGHUP: %s: nothing to apply (inference is off)\n",
                 path.c_str());
  }
}

// --resume DIR: the checkpoint's map back into the pipeline's, before it starts. Throws
// std::runtime_error naming the file and the problem.
std::string resume_map(const std::string& dir, const Config& cfg, Pipeline* pipeline) {
  const std::string path = dir + "/map.ply";
  const MapCheckpoint m = read_map_checkpoint(path);
  if (std::abs(m.voxel_size_m - cfg.voxel.size_m) > 1e-9 * cfg.voxel.size_m)
    throw std::runtime_error("--resume " + path + ": voxel size " + std::to_string(m.voxel_size_m) +
                             " m, this run's voxel.size_m is " + std::to_string(cfg.voxel.size_m));
  std::size_t refused = 0;
  const std::size_t n = pipeline->restore_map(m.voxels, m.last_frame, &refused);
  char buf[512];
  std::snprintf(buf, sizeof buf,
                "--resume: %zu voxels of %s put back (frames up to %u; %zu refused: the map is "
                "full or a key repeats); new frames add to them",
                n, path.c_str(), m.last_frame, refused);
  pipeline->add_summary_section("resumed", [path, n, refused, f = m.last_frame] {
    char b[512];
    std::snprintf(b, sizeof b,
                  "{\"from\": \"%s\", \"voxels\": %zu, \"refused\": %zu, \"last_frame\": %u}",
                  path.c_str(), n, refused, f);
    return std::string(b);
  });
  return buf;
}

// The recording's "echosight.session" metadata: what a replay needs to say what it replays.
std::vector<std::pair<std::string, std::string>> session_metadata(const Config& cfg,
                                                                  const std::string& config_path,
                                                                  const std::string& resume_dir) {
  std::error_code ec;
  const std::string abs =
      config_path.empty() ? "" : std::filesystem::absolute(config_path, ec).string();
  return {{"config_path", abs},
          {"config_dir", abs.empty() ? "" : std::filesystem::path(abs).parent_path().string()},
          {"frames.source", cfg.frames.source},
          {"poses.source", cfg.poses.source},
          {"resumed_from", resume_dir},
          {"realtime_playback", cfg.run.realtime_playback ? "true" : "false"}};
}

// [output] checkpoint_s: the checkpoint writer on its own thread ([threads.checkpoint]).
std::unique_ptr<CheckpointWriter> add_checkpoints(const Config& cfg, const std::string& out_dir,
                                                  Pipeline* pipeline) {
  auto w = std::make_unique<CheckpointWriter>(
      out_dir, cfg.output.checkpoint_s, pipeline->add_snapshot_exchange(true, 1), &pipeline->hash(),
      &pipeline->hash_stage(), cluster_cue(cfg.voxel.occupancy));
  pipeline->add_stage(w.get(), cfg.thread("checkpoint"));
  const CheckpointWriter* c = w.get();
  const double period = cfg.output.checkpoint_s;
  pipeline->add_summary_section("checkpoints", [c, period] {
    char b[640];
    std::snprintf(b, sizeof b,
                  "{\"period_s\": %g, \"written\": %llu, \"failed\": %llu, \"last_voxels\": "
                  "%llu, \"last_write_s\": %.4f, \"error\": \"%s\"}",
                  period, static_cast<unsigned long long>(c->written()),
                  static_cast<unsigned long long>(c->failed()),
                  static_cast<unsigned long long>(c->last_voxels()), c->last_write_s(), c->error());
    return std::string(b);
  });
  return w;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc >= 2 && std::strcmp(argv[1], "fan-detect") == 0)
    return fan_detect_command(argc - 1, argv + 1);

  // Signals go to this thread only (sigtimedwait below); stage threads inherit the mask, and
  // threads that libraries started before main forward them here (runtime/signal_routing.h).
  // Routed first thing, so that no signal that arrives while the sources and the pipeline are
  // still being built (seconds for a large mesh scene) takes its default action: a SIGINT /
  // SIGTERM then ends the start-up at once (below), a SIGUSR1 / SIGHUP waits for the run loop.
  sigset_t sigs;
  sigemptyset(&sigs);
  sigaddset(&sigs, SIGINT);
  sigaddset(&sigs, SIGTERM);
  sigaddset(&sigs, SIGUSR1);
  sigaddset(&sigs, SIGHUP);
  if (const int e = route_signals_to_this_thread(sigs); e != 0)
    std::fprintf(stderr, "echosightd: cannot route signals to the main thread: %s\n",
                 std::strerror(e));

  cli::App app{
      "echosightd: turns a robot-held ultrasound probe's fan images and probe poses into a live 3D "
      "point\n"
      "cloud. With no --config it runs the built-in simulated tank scan at the scanner's real "
      "rate.\n"
      "Subcommand: `echosightd fan-detect FILE` estimates the fan geometry of a recording.\n"
      "Docs: docs/config.md (every config key), docs/file-formats.md (inputs and outputs)."};
  std::string config_path, out_dir = "echosight-out", check_path, pose_source, resume_dir;
  std::string record_path, replay_path;
  int igtl_port = -1;
  double duration = -1;
  bool fast = false, quiet = false, no_realtime = false;
  long long seed = -1;
  int dds_domain = -1;
  app.add_option("--config", config_path,
                 "TOML config: sources, rig geometry, calibration, stages, threads")
      ->check(cli::ExistingFile);
  app.add_option("--out", out_dir,
                 "folder for cloud.ply, cloud.pcd, summary.json (created if missing)")
      ->capture_default_str();
  app.add_option("--check-config", check_path,
                 "validate a config file, print every problem, and exit (0 = valid)");
  app.add_option("--duration", duration, "stop after SECONDS (default: at the end of the source)")
      ->check(cli::NonNegativeNumber);
  app.add_flag("--fast", fast, "replay as fast as the pipeline allows (no pacing, no SCHED_FIFO)");
  app.add_option("--seed", seed, "simulator seed (overrides sim.seed)")
      ->check(cli::NonNegativeNumber);
  app.add_option(
      "--pose-source", pose_source,
      "rtde://HOST[:PORT]: poses from a Universal Robots controller (docs/ur-rtde.md);\n"
      "can:IFACE or can:fd:N: live from the CAN bridge; candump:FILE: a candump log of it\n"
      "(docs/can-protocol.md). Overrides poses.*");
  app.add_option("--dds-domain", dds_domain,
                 "publish on DDS domain N (sets dds.enabled; docs/dds.md)")
      ->check(cli::Range(0, 232));
  app.add_option("--resume", resume_dir,
                 "go on with the map of an earlier run from its checkpoint DIR/map.ply (written "
                 "every output.checkpoint_s; docs/operations.md)")
      ->check(cli::ExistingDirectory);
  app.add_option("--record", record_path,
                 "record the session to FILE.mcap: frames, poses, points, scenes, status and the "
                 "config, as ROS 2 messages (sets record.path; docs/file-formats.md)");
  app.add_option("--replay", replay_path,
                 "replay a session recorded with --record, with its recorded config (both sources "
                 "read FILE.mcap; --fast: as fast as the pipeline allows)")
      ->check(cli::ExistingFile)
      ->excludes(app.get_option("--config"));
  app.add_option("--igtl-port", igtl_port,
                 "serve the fan image, probe pose and map to 3D Slicer over OpenIGTLink on this "
                 "TCP port (sets igtl.enabled; 0: any free port, logged; docs/operations.md)")
      ->check(cli::Range(0, 65535));
  app.add_flag("--no-realtime", no_realtime, "do not ask for SCHED_FIFO or mlockall");
  app.add_flag("-q,--quiet", quiet, "no progress line");
  ECHOSIGHT_CLI_PARSE(app, argc, argv);

  if (!check_path.empty()) {
    const ConfigResult r = load_config(check_path);
    for (const auto& e : r.errors) std::fprintf(stderr, "%s\n", e.c_str());
    if (r.errors.empty()) std::printf("%s: valid\n", check_path.c_str());
    return r.errors.empty() ? 0 : 2;
  }

  ConfigResult cr;
  std::string replay_said;
  if (!replay_path.empty()) {
    try {
      cr = replay_config(replay_path, &replay_said);
    } catch (const std::exception& e) {
      std::fprintf(stderr, "echosightd: --replay %s\n", e.what());
      return 2;
    }
  } else {
    cr = load_config(config_path);
  }
  if (!cr.errors.empty()) {
    for (const auto& e : cr.errors) std::fprintf(stderr, "echosightd: %s\n", e.c_str());
    return 2;
  }
  Config& cfg = cr.config;
  if (!pose_source.empty()) {
    if (const std::string e = set_pose_source_url(&cfg, pose_source); !e.empty()) {
      std::fprintf(stderr, "echosightd: --pose-source %s\n", e.c_str());
      return 2;
    }
  }
  if (duration >= 0) cfg.run.duration_s = duration;
  if (fast) cfg.run.realtime_playback = false;
  if (seed >= 0) cfg.sim.seed = static_cast<std::uint64_t>(seed);
  if (quiet) cfg.run.progress = false;
  if (!record_path.empty()) cfg.record.path = record_path;
  if (igtl_port >= 0) {
    cfg.igtl.enabled = true;
    cfg.igtl.port = igtl_port;
  }
  if (!replay_said.empty())
    std::fprintf(stderr, "echosightd: replaying %s (recorded: %s)\n", replay_path.c_str(),
                 replay_said.c_str());
  if (dds_domain >= 0) {
    cfg.dds.enabled = true;
    cfg.dds.domain_id = dds_domain;
  }
  const bool realtime = cfg.run.realtime_playback && !no_realtime;
  // Before the sources and DDS start their threads (each would get its own malloc arena).
  if (realtime && cfg.run.lock_memory) configure_allocator_for_realtime(cfg.run.heap_reserve_mib);

  std::error_code ec;
  std::filesystem::create_directories(out_dir, ec);
  if (ec) {
    std::fprintf(stderr, "echosightd: --out %s: %s\n", out_dir.c_str(), ec.message().c_str());
    return 2;
  }

  std::unique_ptr<Pipeline> pipeline;
  std::unique_ptr<dds::DdsOutput> dds_output;           // destroyed first, after pipeline->join()
  std::unique_ptr<seg::SegmentationOutput> seg_output;  // destroyed before the DDS output
  std::unique_ptr<CheckpointWriter> checkpoints;
  std::unique_ptr<RecordOutput> recording;
  std::unique_ptr<IgtlOutput> igtl;
  std::string resumed;  // what --resume put back, for the log
  Sources sources;
  // Start-up (a large mesh scene, the weights, DDS discovery) runs on a builder thread while
  // this thread keeps taking signals: a SIGINT / SIGTERM before the scan has begun ends the
  // process at once (nothing was scanned, so there is nothing to write), however long the
  // start-up would have taken. The builder inherits the blocked signal set.
  std::string startup_error;
  std::atomic<bool> built{false};
  std::thread builder([&] {
    try {
      sources = make_sources(cfg);
      pipeline =
          std::make_unique<Pipeline>(cfg, std::move(sources.frames), std::move(sources.poses),
                                     cfg.run.realtime_playback, realtime);
      if (!resume_dir.empty()) resumed = resume_map(resume_dir, cfg, pipeline.get());
      if (cfg.output.checkpoint_s > 0) checkpoints = add_checkpoints(cfg, out_dir, pipeline.get());
      if (cfg.igtl.enabled) igtl = std::make_unique<IgtlOutput>(cfg, pipeline.get());
      if (!cfg.record.path.empty())
        recording = std::make_unique<RecordOutput>(
            cfg, config_path, session_metadata(cfg, config_path, resume_dir), pipeline.get());
      if (cfg.dds.enabled) dds_output = std::make_unique<dds::DdsOutput>(cfg, pipeline.get());
      if (cfg.inference.enabled) {
        seg_output =
            std::make_unique<seg::SegmentationOutput>(cfg, pipeline.get(), dds_output != nullptr);
        if (dds_output) dds_output->publisher().attach_inference(seg_output->results());
      }
    } catch (const std::exception& e) {
      startup_error = e.what();
    }
    built.store(true, std::memory_order_release);
  });
  // Only the two stop signals are taken here; a SIGUSR1 or SIGHUP stays pending (blocked) until
  // the run loop takes it.
  sigset_t stop_sigs;
  sigemptyset(&stop_sigs);
  sigaddset(&stop_sigs, SIGINT);
  sigaddset(&stop_sigs, SIGTERM);
  while (!built.load(std::memory_order_acquire)) {
    timespec to{0, 50'000'000};
    const int sig = sigtimedwait(&stop_sigs, nullptr, &to);
    if (sig == SIGINT || sig == SIGTERM) {
      std::fprintf(stderr, "echosightd: %s during start-up: exiting before the scan began\n",
                   strsignal(sig));
      std::fflush(stderr);
      // Ended by the signal itself (its default action), as if start-up had not blocked it:
      // systemd counts that a clean stop, a shell sees 128 + the signal.
      std::signal(sig, SIG_DFL);
      sigset_t one;
      sigemptyset(&one);
      sigaddset(&one, sig);
      pthread_sigmask(SIG_UNBLOCK, &one, nullptr);
      std::raise(sig);
      std::_Exit(128 + sig);
    }
  }
  builder.join();
  if (!startup_error.empty()) {
    std::fprintf(stderr, "echosightd: %s\n", startup_error.c_str());
    return 2;
  }
  if (!resumed.empty()) std::fprintf(stderr, "echosightd: %s\n", resumed.c_str());
  if (igtl)
    std::fprintf(stderr,
                 "echosightd: OpenIGTLink server on %s:%d (IMAGE %s, TRANSFORM %s, "
                 "POLYDATA %s)\n",
                 cfg.igtl.bind.c_str(), igtl->server().port(), cfg.igtl.image_name.c_str(),
                 cfg.igtl.transform_name.c_str(), cfg.igtl.cloud_name.c_str());
  if (realtime && cfg.run.lock_memory) {
    if (const std::string w = lock_memory(); !w.empty())
      std::fprintf(stderr, "echosightd: warning: %s; pages may fault under memory pressure\n",
                   w.c_str());
  }

  // Test hook (docs/operations.md): ECHOSIGHT_TEST_HANG_STAGE=<stage>:<seconds> makes that stage
  // hang that long after start, so the watchdog test can see the ping stop.
  Stage* hang_stage = nullptr;
  double hang_after_s = 0;
  if (const char* h = std::getenv("ECHOSIGHT_TEST_HANG_STAGE")) {
    const std::string spec = h;
    const auto colon = spec.find(':');
    hang_stage = pipeline->find_stage(spec.substr(0, colon));
    hang_after_s = colon == std::string::npos ? 0 : std::atof(spec.c_str() + colon + 1);
    if (!hang_stage)
      std::fprintf(stderr, "echosightd: ECHOSIGHT_TEST_HANG_STAGE: no stage '%s'\n", h);
  }
  ServiceNotifier notifier(cfg.service.stall_timeout_s);

  const TimeNs t_start = monotonic_ns();
  pipeline->start();
  bool warned = false, checkpoint_failed = false, record_failed = false, drift_said = false;
  const bool tty = isatty(STDERR_FILENO);
  TimeNs next_progress = t_start + (tty ? 1 : 5) * kNsPerSecond;
  while (!pipeline->finished()) {
    timespec to{0, 100'000'000};
    const int sig = sigtimedwait(&sigs, nullptr, &to);
    if (sig == SIGINT || sig == SIGTERM) {
      std::fprintf(stderr, "\nechosightd: %s: draining the pipeline and writing outputs\n",
                   strsignal(sig));
      notifier.stopping();
      pipeline->request_stop();
    } else if (sig == SIGUSR1) {
      pipeline->print_stats(stderr);
    } else if (sig == SIGHUP) {
      reload_config(config_path, seg_output.get());
    }
    const TimeNs now = monotonic_ns();
    if (hang_stage && seconds_from_ns(now - t_start) >= hang_after_s) {
      std::fprintf(stderr, "echosightd: test hook: stage %s hangs now\n", hang_stage->name());
      hang_stage->test_hang.store(true);
      hang_stage = nullptr;
    }
    // One status sample a turn: the DDS status topic, the watchdog and the progress line all
    // read this one.
    const PipelineStatusMsg& status = pipeline->publish_status();
    notifier.tick(status, now);
    if (!warned) {
      const auto w = pipeline->thread_warnings();
      if (status.all_started()) {
        warned = true;
        if (!w.empty()) {
          std::fprintf(
              stderr,
              "echosightd: warning: thread settings not granted, running with the fallback "
              "(unpinned and/or SCHED_OTHER):\n");
          for (const auto& s : w) std::fprintf(stderr, "  %s\n", s.c_str());
        }
      }
    }
    if (checkpoints && !checkpoint_failed && checkpoints->failed() > 0) {
      checkpoint_failed = true;
      std::fprintf(stderr,
                   "\nechosightd: checkpoint failed: %s (counted in summary.json checkpoints; "
                   "scanning goes on, the next checkpoint tries again)\n",
                   checkpoints->error());
    }
    if (recording && !record_failed && recording->recorder().failed()) {
      record_failed = true;
      std::fprintf(stderr,
                   "\nechosightd: recording stopped: %s (what was written stays readable; counted "
                   "in summary.json record; scanning goes on)\n",
                   recording->error());
    }
    if (!drift_said && status.calib_health.state == CalibHealthState::kDrift) {
      drift_said = true;
      const CalibHealthFigure& h = status.calib_health;
      std::fprintf(stderr,
                   "\nechosightd: calibration health: drift: the last pass lies %.2f mm from the "
                   "passes before it (baseline %.2f mm, ratio %.2f): the probe holder may have "
                   "moved; check it and recalibrate (docs/calibration.md \"Live health\")\n",
                   h.residual_mm, h.baseline_mm, h.ratio);
    }
    if (cfg.run.duration_s > 0 && seconds_from_ns(now - t_start) >= cfg.run.duration_s)
      pipeline->request_stop();
    if (cfg.run.progress && now >= next_progress) {
      progress_line(status, seconds_from_ns(now - t_start), tty);
      next_progress = now + (tty ? 1 : 5) * kNsPerSecond;
    }
  }
  // The map is final: this sample carries the run's totals (the DDS publisher's last status).
  pipeline->publish_status();
  // A live pose source never ends by itself: once the frames are done, stop it.
  if (pipeline->pose_source().is_live()) pipeline->request_stop();
  pipeline->join();
  const double wall = seconds_from_ns(monotonic_ns() - t_start);
  if (cfg.run.progress) {
    progress_line(pipeline->publish_status(), wall, tty);
    if (tty) std::fprintf(stderr, "\n");
  }
  if (recording && !recording->close() && !record_failed)
    std::fprintf(stderr, "echosightd: recording %s: %s\n", cfg.record.path.c_str(),
                 recording->error());
  for (const std::string& why :
       {pipeline->frame_source().end_reason(), pipeline->pose_source().end_reason()})
    if (!why.empty()) std::fprintf(stderr, "echosightd: source ended early: %s\n", why.c_str());
  std::size_t written = 0;
  try {
    written = write_run_outputs(*pipeline, out_dir, wall, config_path,
                                seg_output ? seg_output->latest().segmentation() : nullptr);
    if (seg_output) {
      ObjectOutputOptions o;
      o.t_start_ns = t_start;
      o.sim = sources.simulation.get();
      (void)write_object_outputs(seg_output->latest(), out_dir, o);
    }
    if (dds_output) {
      std::ofstream d(out_dir + "/dds.json");
      d << dds_output->summary_json_fields() << "\n";
      if (!d) throw std::runtime_error(out_dir + "/dds.json: write failed");
    }
    if (sources.simulation)
      write_sim_truth(*sources.simulation, out_dir, pipeline->frame_totals().in);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "echosightd: %s\n", e.what());
    return 1;
  }
  if (!quiet) pipeline->print_stats(stderr);
  std::fprintf(stderr,
               "echosightd: wrote %s/cloud.ply, cloud.pcd, summary.json (%zu voxels of %zu in the "
               "evidence map)%s\n",
               out_dir.c_str(), written, pipeline->hash().size(),
               !seg_output ? ""
               : seg_output->latest().completion()
                   ? ", object.ply, object_completed.ply, objects.json"
                   : ", object.ply, objects.json");
  return 0;
}
