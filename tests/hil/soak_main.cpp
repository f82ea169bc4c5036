// echosight-hil-soak (run as tests/hil/soak): the hardware-in-loop soak. Starts the rig the way
// the scanning computer runs it - echosight-bridge-sim on a CAN bus (a socketpair relay here),
// the simulated scanner's video on a FIFO that OpenCV reads (echosight-sim-video), echosightd
// with inference and DDS under a NOTIFY_SOCKET watchdog, two echosight-headset subscribers on
// loopback - injects faults on a schedule, and checks the pass criteria (docs/hil-soak.md).
#include <fcntl.h>
#include <linux/can.h>
#include <poll.h>
#include <signal.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "pipeline/cli/cli_app.h"
#include "pipeline/runtime/clock.h"
#include "tests/hil/rig_bus.h"
#include "tests/hil/rig_process.h"
#include "tests/hil/soak_report.h"

using namespace echosight;
using namespace echosight::hil;
namespace fs = std::filesystem;

namespace {

std::atomic<bool> g_stop{false};
void on_signal(int) { g_stop = true; }

TimeNs wall_ns() {
  timespec t{};
  clock_gettime(CLOCK_REALTIME, &t);
  return static_cast<TimeNs>(t.tv_sec) * kNsPerSecond + t.tv_nsec;
}

void sleep_s(double s) { std::this_thread::sleep_for(std::chrono::duration<double>(s)); }

std::string fmt_s(double v) {
  char b[32];
  std::snprintf(b, sizeof b, "%.3f", v);
  return b;
}

// A command's stdout, read until it ends or a stop is asked for (then it is sent SIGTERM):
// cyclictest runs 10 s, and a SIGTERM to the soak must not wait for it.
std::string run_capture(const std::string& cmd) {
  int p[2];
  if (::pipe2(p, O_CLOEXEC) != 0) return "";
  const pid_t pid = ::fork();
  if (pid == 0) {
    ::dup2(p[1], 1);
    ::execl("/bin/sh", "sh", "-c", cmd.c_str(), static_cast<char*>(nullptr));
    ::_exit(127);
  }
  ::close(p[1]);
  std::string out;
  char buf[512];
  while (pid > 0) {
    if (g_stop) {
      ::kill(pid, SIGTERM);
      break;
    }
    pollfd pf{p[0], POLLIN, 0};
    if (::poll(&pf, 1, 100) <= 0) continue;
    const ssize_t n = ::read(p[0], buf, sizeof buf);
    if (n <= 0) break;
    out.append(buf, static_cast<std::size_t>(n));
  }
  ::close(p[0]);
  if (pid > 0) ::waitpid(pid, nullptr, 0);
  return out;
}

void write_rig_config(const std::string& path, const std::string& fifo,
                      const std::string& poses_path, int domain, double fps, double scan_s,
                      bool inference, const std::string& weights, double budget_s) {
  std::ofstream f(path);
  f << "# Written by tests/hil/soak (docs/hil-soak.md).\n"
    << "[run]\nprogress = false\n"
    << "[frames]\nsource = \"video\"\npath = \"" << fifo << "\"\n"
    << "[poses]\nsource = \"can\"\npath = \"" << poses_path << "\"\ncan_capture_latency_s = 0.005\n"
    << "[dds]\nenabled = true\nframe_trace = true\ndomain_id = " << domain << "\n"
    << "[inference]\nenabled = " << (inference ? "true" : "false") << "\nweights = \"" << weights
    << "\"\ncycle_period_s = 1.0\nbudget_s = " << budget_s
    << "\n"
    // A bounded map (49k voxels) that fills within the warm-up: after that, memory must not
    // grow at all, which a map still growing into new ground would hide.
    << "[voxel]\ncapacity = 65536\n"
    << "[sim]\npreset = \"quick\"\nfps = " << fps << "\n"
    << "[sim.trajectory]\nkind = \"freehand\"\nfreehand_duration_s = " << scan_s << "\n";
}

}  // namespace

int main(int argc, char** argv) {
  cli::App app{
      "tests/hil/soak: the hardware-in-loop soak of the whole rig with faults on a schedule.\n"
      "Writes DIR/report.json, report.md and PNG plots; exits 0 when every criterion passes.\n"
      "See docs/hil-soak.md."};
  double duration = 300, fps = 30;
  std::string out, build, source;
  bool no_inference = false, no_faults = false;
  app.add_option("--duration", duration, "seconds of soak (faults are placed in proportion)")
      ->required()
      ->check(cli::Range(60.0, 86400.0));
  app.add_option("--out", out, "output folder (created)")->required();
  app.add_option("--fps", fps, "scanner frame rate")
      ->check(cli::Range(5.0, 120.0))
      ->capture_default_str();
  app.add_option("--build", build, "build folder holding the programs")->required();
  app.add_option("--source", source, "source tree (profiles, shipped weights)")->required();
  app.add_flag("--no-inference", no_inference, "run without the segmentation worker");
  app.add_flag("--no-faults", no_faults, "run the rig without injecting faults");
  std::string can_iface;
  app.add_option("--can", can_iface,
                 "put the bridge on this real or virtual CAN interface (e.g. vcan0, needs "
                 "SocketCAN) instead of the socketpair bus relay");
  ECHOSIGHT_CLI_PARSE(app, argc, argv);
  if (!can_iface.empty()) {
    const int probe = ::socket(PF_CAN, SOCK_RAW, CAN_RAW);
    if (probe < 0) {
      std::fprintf(stderr,
                   "soak: --can %s: socket(PF_CAN): %s (no SocketCAN here; without --can the "
                   "bridge runs on the socketpair bus)\n",
                   can_iface.c_str(), std::strerror(errno));
      return 2;
    }
    ::close(probe);
  }
  // No SA_RESTART: a blocking wait returns (EINTR) and the loops see g_stop.
  struct sigaction sa {};
  sa.sa_handler = on_signal;
  sigemptyset(&sa.sa_mask);
  ::sigaction(SIGINT, &sa, nullptr);
  ::sigaction(SIGTERM, &sa, nullptr);
  ::signal(SIGPIPE, SIG_IGN);

  fs::remove_all(out);
  fs::create_directories(out);
  out = fs::absolute(out).string();
  const std::string fifo = out + "/video.y4m", cfg = out + "/rig.toml",
                    cfg_small_budget = out + "/rig-small-budget.toml",
                    cfg_normal_budget = out + "/rig-normal-budget.toml";
  ::mkfifo(fifo.c_str(), 0600);
  const int domain = 100 + static_cast<int>(::getpid() % 100);
  const std::string weights = source + "/inference/weights/pointnet_seg_cpu.esw";
  const std::string poses_path = can_iface.empty() ? "fd:3" : can_iface;
  write_rig_config(cfg, fifo, poses_path, domain, fps, duration + 30, !no_inference, weights, 0.5);
  write_rig_config(cfg_small_budget, fifo, poses_path, domain, fps, duration + 30, !no_inference,
                   weights, 0.0001);
  fs::copy_file(cfg, cfg_normal_budget, fs::copy_options::overwrite_existing);
  const std::vector<std::string> dds_env = {"CYCLONEDDS_URI=file://" + source +
                                            "/pipeline/dds/profiles/loopback.xml"};
  const double D = duration;

  // The schedule (scan seconds), in proportion to the duration: every fault twice. The first
  // round (0.06 - 0.39 D) is part of the warm-up - a fault path's first run may allocate for
  // good (a decoder context, a DDS proxy) - and RSS is judged from 0.40 D, across the second
  // round (0.42 - 0.75 D), which must add nothing. The daemon is killed at 0.80 D.
  std::vector<SoakFault> faults;
  std::vector<std::string> can_faults, video_faults;
  struct TimedAction {
    double t_s;
    std::function<void()> act;
    bool done = false;
  };
  std::vector<TimedAction> actions;  // harness-made faults, filled once the rig exists
  auto at = [&](double f) { return f * D; };
  constexpr int kRounds = 2;
  constexpr double kRoundStart[kRounds] = {0.05, 0.41}, kDaemonKill = 0.80;
  const double slow_ms = 3000.0 / fps;  // three frame periods per batch: a third of the rate
  std::vector<SlowSubscriber> slow_windows;
  std::vector<double> headset_kills;
  std::vector<std::pair<double, double>> budget_windows;
  if (!no_faults) {
    for (int k = 0; k < kRounds; ++k) {
      const double o = kRoundStart[k];
      const std::string n = "." + std::to_string(k + 1);
      auto t = [&](double f) { return fmt_s(at(o + f)); };
      auto add = [&](const char* name, double f, double len, const char* evidence, double amount) {
        faults.push_back({name + n, at(o + f), at(o + f) + len, evidence, amount});
      };
      add("can.bad_crc_burst", 0.01, 0.1, "poses.rejected_bad_crc", 20);
      add("can.counter_skips", 0.03, 0.1, "poses.counter_gaps", 1);
      add("can.bus_off", 0.05, 0.3, "poses.restarted", 1);
      add("video.doubled_frames", 0.07, 30 / fps, "grabber.no_frame_sync", 25);
      add("can.silence_2s", 0.09, 2, "poses.silences", 1);
      add("video.torn_frame", 0.12, 0.1, "frames.stream_reopens", 1);
      add("can.clock_step", 0.14, 0.1, "poses.clock_resets", 1);
      add("headset.killed_and_restarted", 0.16, 2, "", 0);
      add("video.stall_1s", 0.19, 1, "frames.pulses_without_frame", 0.9 * fps);
      if (!no_inference)
        add("inference.budget_too_small", 0.22, at(0.06), "segmentation.budget_miss", 1);
      add("headset.slow_subscriber", 0.30, at(0.04), "", 0);
      can_faults.insert(can_faults.end(),
                        {"bad_crc@" + t(0.01) + ":20", "skip_counter@" + t(0.03) + ":5",
                         "bus_off@" + t(0.05) + ":300000", "silence@" + t(0.09) + ":2000000",
                         "clock_step@" + t(0.14) + ":-200000"});
      video_faults.insert(video_faults.end(), {"double@" + t(0.07) + ":30", "torn@" + t(0.12),
                                               "stall@" + t(0.19) + ":1"});
      headset_kills.push_back(at(o + 0.16));
      if (!no_inference) budget_windows.push_back({at(o + 0.22), at(o + 0.28)});
      slow_windows.push_back({at(o + 0.30), at(o + 0.34), "headset-slow-" + std::to_string(k + 1)});
    }
    faults.push_back({"daemon.sigkill_and_restart", at(kDaemonKill), at(kDaemonKill) + 1, "", 0});
  }

  // A rig config the daemon refuses would only show as a restart loop: check it first.
  const std::string check =
      run_capture(build + "/echosightd --check-config " + cfg + " 2>&1; echo rc=$?");
  if (check.find("rc=0") == std::string::npos && !g_stop) {
    std::fprintf(stderr, "soak: echosightd refuses the rig config %s:\n%s", cfg.c_str(),
                 check.c_str());
    return 2;
  }

  // The machine's scheduling-jitter floor, before anything else runs.
  SoakRecord rec;
  std::fprintf(stderr, "soak: cyclictest 10 s (scheduling-jitter floor)\n");
  rec.cyclictest_output = run_capture("cyclictest -q -m -D 10 -i 1000 -t 1 -p 80 2>&1");
  if (rec.cyclictest_output.find("Max:") == std::string::npos && !g_stop)
    rec.cyclictest_output = run_capture("cyclictest -q -D 10 -i 1000 -t 1 2>&1");
  if (g_stop) {
    std::fprintf(stderr, "soak: stopped by a signal before the rig started\n");
    return 130;
  }
  std::ofstream(out + "/cyclictest.txt") << rec.cyclictest_output;

  // The bus: a socketpair relay that outlives daemon restarts, or a CAN interface.
  std::unique_ptr<CanBusRelay> relay;
  int bus[2] = {-1, -1};
  if (can_iface.empty()) {
    if (::socketpair(AF_UNIX, SOCK_SEQPACKET | SOCK_CLOEXEC, 0, bus) != 0) {
      std::perror("soak: socketpair");
      return 2;
    }
    relay = std::make_unique<CanBusRelay>(bus[1]);
  }
  NotifyListener notify(out + "/notify.sock");
  const TimeNs start = monotonic_ns() + 2 * kNsPerSecond;
  rec.scan_start_wall_ns = wall_ns() + (start - monotonic_ns());
  rec.scan_start_monotonic_ns = start;
  rec.rss_judged_from_s = no_faults ? 60 : std::max(60.0, at(0.40));
  const std::string start_s = std::to_string(start), scan_len = fmt_s(D + 25);
  std::vector<std::string> bargs = {build + "/firmware_bridge/echosight-bridge-sim",
                                    "--config",
                                    cfg,
                                    "--start-ns",
                                    start_s,
                                    "--duration",
                                    scan_len};
  for (const auto& f : can_faults) bargs.insert(bargs.end(), {"--fault", f});
  if (relay)
    bargs.insert(bargs.end(), {"--fd", "3"});
  else
    bargs.insert(bargs.end(), {"--interface", can_iface});
  RigProcess bridge(bargs, out + "/bridge.log", {}, bus[0]);
  if (bus[0] >= 0) ::close(bus[0]);
  std::vector<std::string> vargs = {build + "/echosight-sim-video",
                                    "--config",
                                    cfg,
                                    "--out",
                                    fifo,
                                    "--start-ns",
                                    start_s,
                                    "--duration",
                                    scan_len};
  for (const auto& f : video_faults) vargs.insert(vargs.end(), {"--fault", f});
  RigProcess video(vargs, out + "/video.log");

  auto headset_args = [&](const std::string& dir, bool logs) {
    std::vector<std::string> a = {build + "/echosight-headset",
                                  "--out",
                                  out + "/" + dir,
                                  "--duration",
                                  fmt_s(D + 60),
                                  "--domain",
                                  std::to_string(domain),
                                  "--png-period",
                                  "30"};
    if (logs)
      a.insert(a.end(),
               {"--status-log", out + "/status.jsonl", "--latency-log",
                out + "/" + dir + "/latency.csv", "--trace-log", out + "/" + dir + "/trace.csv"});
    fs::create_directories(out + "/" + dir);
    return a;
  };
  RigProcess steady(headset_args("headset-steady", true), out + "/headset-steady.log", dds_env);
  RigProcess restarted(headset_args("headset-restarted-1", false), out + "/headset-restarted.log",
                       dds_env);

  std::vector<std::string> denv = dds_env;
  denv.push_back("NOTIFY_SOCKET=" + out + "/notify.sock");
  denv.push_back("WATCHDOG_USEC=2000000");
  // The allocation counter (tests/hil/alloc_count_preload.cpp), where the build has it.
  const std::string alloc_lib = build + "/tests/hil/libechosight_alloc_count.so";
  rec.alloc_counted = fs::exists(alloc_lib);
  if (rec.alloc_counted) {
    denv.push_back("LD_PRELOAD=" + alloc_lib);
    denv.push_back("ECHOSIGHT_ALLOC_WARMUP_S=20");
  }
  auto start_daemon = [&](int run) {
    std::vector<std::string> env = denv;
    if (rec.alloc_counted)
      env.push_back("ECHOSIGHT_ALLOC_REPORT=" + out + "/daemon-run-" + std::to_string(run) +
                    ".alloc");
    int pair[2] = {-1, -1};
    if (relay) {
      if (::socketpair(AF_UNIX, SOCK_SEQPACKET | SOCK_CLOEXEC, 0, pair) != 0)
        throw std::runtime_error("socketpair");
      relay->attach_host(pair[1]);
    }
    RigProcess d({build + "/echosightd", "--config", cfg, "--out",
                  out + "/daemon-run-" + std::to_string(run), "-q"},
                 out + "/daemon-run-" + std::to_string(run) + ".log", env, pair[0]);
    if (pair[0] >= 0) ::close(pair[0]);
    ++rec.daemon_starts;
    return d;
  };
  // A killed run writes nothing; the final run's outputs are moved to DIR/daemon at the end.
  int run = 1;
  RigProcess daemon = start_daemon(run);
  std::ofstream rss(out + "/rss.csv");
  rss << "t_s,run,rss_kib\n";
  std::fprintf(stderr, "soak: %.0f s at %.0f frames/s, output in %s\n", D, fps, out.c_str());

  double next_rss = 0, next_progress = 0, daemon_spawn_s = -1, restart_due_s = -1;
  int headset_generation = 1;
  for (double tk : headset_kills) {
    actions.push_back({tk, [&] {
                         restarted.signal(SIGKILL);
                         restarted.wait(5);
                       }});
    actions.push_back(
        {tk + 2, [&] {
           restarted = RigProcess(
               headset_args("headset-restarted-" + std::to_string(++headset_generation), false),
               out + "/headset-restarted.log", dds_env);
         }});
  }
  for (const auto& [t0, t1] : budget_windows) {
    actions.push_back({t0, [&] {
                         fs::copy_file(cfg_small_budget, cfg, fs::copy_options::overwrite_existing);
                         daemon.signal(SIGHUP);
                       }});
    actions.push_back({t1, [&] {
                         fs::copy_file(cfg_normal_budget, cfg,
                                       fs::copy_options::overwrite_existing);
                         daemon.signal(SIGHUP);
                       }});
  }
  std::vector<RigProcess> slow(slow_windows.size());
  for (std::size_t i = 0; i < slow_windows.size(); ++i) {
    actions.push_back({slow_windows[i].t0_s, [&, i] {
                         auto a = headset_args(slow_windows[i].dir, false);
                         a.insert(a.end(), {"--slow-ms", fmt_s(slow_ms)});
                         slow[i] = RigProcess(a, out + "/" + slow_windows[i].dir + ".log", dds_env);
                       }});
    actions.push_back({slow_windows[i].t1_s, [&, i] {
                         slow[i].signal(SIGTERM);
                         slow[i].wait(10);
                       }});
  }
  if (!no_faults)
    actions.push_back({at(kDaemonKill), [&] {
                         daemon.signal(SIGKILL);
                         daemon.wait(5);
                         if (relay) relay->detach_host();
                         restart_due_s = at(kDaemonKill) + 1.0;  // RestartSec=1s
                       }});
  TimeNs last_ping_seen = 0;
  bool in_gap = false;
  while (!g_stop) {
    const double t = seconds_from_ns(monotonic_ns() - start);
    if (t >= D) break;
    if (daemon_spawn_s < 0) daemon_spawn_s = t;
    // Unexpected exit: systemd would restart it after RestartSec=1s.
    if (restart_due_s < 0 && !daemon.running()) {
      ++rec.unexpected_exits;
      std::fprintf(stderr, "soak: echosightd exited (rc %d) at %.1f s; restarting\n",
                   daemon.exit_code(), t);
      restart_due_s = t + 1.0;
    }
    if (restart_due_s >= 0 && t >= restart_due_s) {
      daemon = start_daemon(++run);
      rec.restart_spawn_s.push_back(t);
      restart_due_s = -1;
      daemon_spawn_s = t;
      last_ping_seen = 0;
    }
    // Watchdog, as systemd judges it: no WATCHDOG=1 for WatchdogSec while the daemon runs.
    const TimeNs ping = notify.last_watchdog_ns();
    if (restart_due_s < 0 && ping > 0 && t - daemon_spawn_s > 5) {
      const double gap = seconds_from_ns(monotonic_ns() - ping);
      rec.max_watchdog_gap_s = std::max(rec.max_watchdog_gap_s, ping == last_ping_seen ? gap : 0.0);
      if (gap > 2.0 && !in_gap) ++rec.watchdog_trips, in_gap = true;
      if (gap <= 2.0) in_gap = false;
    }
    last_ping_seen = ping;
    for (TimedAction& a : actions)
      if (!a.done && t >= a.t_s) a.act(), a.done = true;
    if (t >= next_rss) {
      const long kib = daemon.running() ? daemon.rss_kib() : -1;
      if (kib > 0) rss << fmt_s(t) << "," << run << "," << kib << "\n" << std::flush;
      next_rss = t + 1;
    }
    if (t >= next_progress) {
      std::fprintf(stderr, "soak: %.0f / %.0f s\n", t, D);
      next_progress = t + 30;
    }
    sleep_s(0.1);
  }
  std::fprintf(stderr, "soak: stopping the rig\n");
  const bool interrupted = g_stop;
  if (interrupted) {
    // Asked to stop (SIGINT / SIGTERM): every process at once, not one after the other; the
    // report is still written, from what the run got to.
    std::fprintf(stderr, "soak: stopped by a signal at %.1f s: the report is partial\n",
                 seconds_from_ns(monotonic_ns() - start));
    for (RigProcess* p : {&steady, &restarted, &video, &bridge}) p->signal(SIGTERM);
  }
  daemon.signal(SIGTERM);
  rec.final_daemon_rc = daemon.wait(30);
  rec.final_stop_in_time = rec.final_daemon_rc >= 0;
  const std::string last_dir = out + "/daemon-run-" + std::to_string(run);
  for (int i = 1; i <= run; ++i)
    rec.alloc_reports.push_back(out + "/daemon-run-" + std::to_string(i) + ".alloc");
  if (fs::exists(last_dir)) {
    fs::remove_all(out + "/daemon");
    fs::rename(last_dir, out + "/daemon");
  }
  if (!interrupted) sleep_s(1.0);
  for (RigProcess* p : {&steady, &restarted}) p->signal(SIGTERM);
  rec.rig_exit_codes.push_back({"headset-steady", steady.wait(20)});
  rec.rig_exit_codes.push_back({"headset-restarted", restarted.wait(20)});
  video.signal(SIGTERM);
  bridge.signal(SIGTERM);
  rec.rig_exit_codes.push_back({"sim-video", video.wait(10)});
  rec.rig_exit_codes.push_back({"bridge-sim", bridge.wait(10)});
  rec.bus_frames_forwarded = relay ? relay->forwarded() : 0;
  rec.bus_frames_lost = relay ? relay->lost_no_host() : 0;
  rec.out_dir = out;
  rec.duration_s = D;
  rec.fps = fps;
  rec.inference = !no_inference;
  rec.faults = faults;
  rec.slow_subscribers = slow_windows;
  std::string line;
  const bool pass = write_soak_report(rec, &line);
  std::fprintf(stderr, "soak: %s (%s/report.md)\n", line.c_str(), out.c_str());
  if (interrupted) return 130;
  return pass ? 0 : 1;
}
