// echosight-bridge-sim: the bridge firmware core playing echosight's simulated scan over CAN
// (docs/can-protocol.md). Output: a candump log (--log FILE, as fast as it can be written, no
// CAN interface needed), an open socket it inherited (--fd N: one end of a socketpair), or a
// CAN interface (--interface can0, where the kernel has AF_CAN), the last two in real time.
#include <unistd.h>

#include <cstdio>
#include <ctime>

#include "firmware_bridge/host/socketcan.h"
#include "firmware_bridge/simulator/bridge_sim.h"
#include "pipeline/cli/cli_app.h"
#include "pipeline/config/config.h"

using namespace echosight;
using namespace echosight::can;

int main(int argc, char** argv) {
  cli::App app{
      "echosight-bridge-sim: the CAN bridge firmware core playing echosight's simulated scan:\n"
      "poses (125/500 Hz, classic 4-frame or CAN FD), frame-sync pulses at the video rate, time\n"
      "sync, heartbeat, with fault injection. See docs/can-protocol.md."};
  std::string config_path, log_path, iface;
  int fd = -1, pose_rate = 0;
  double duration = 0, drift_ppm = 0, jitter_us = 0, latency_us = 150, epoch = -1;
  bool can_fd = false;
  std::vector<std::string> faults;
  app.add_option("--config", config_path,
                 "echosightd config whose [sim] table and rig define the scan")
      ->check(cli::ExistingFile);
  app.add_option("--log", log_path,
                 "write the traffic as a candump log to FILE ('-': stdout), without pacing");
  app.add_option("--fd", fd,
                 "send over this inherited socket (AF_UNIX SOCK_SEQPACKET or CAN), in real time");
  app.add_option("--interface", iface, "send on this CAN interface (needs AF_CAN), in real time");
  app.add_option("--duration", duration, "seconds of traffic (0: the whole scan plus 0.2 s)")
      ->check(cli::NonNegativeNumber);
  app.add_option("--pose-rate", pose_rate,
                 "pose rate, Hz: 125 (CB3-like) or 500 (0: sim.pose_rate_hz)")
      ->check(cli::IsMember({0, 125, 500}));
  app.add_flag("--can-fd", can_fd,
               "send poses as one CAN FD frame (PoseFd) instead of 4 classic frames");
  app.add_option("--drift-ppm", drift_ppm, "bridge clock rate error, ppm")->capture_default_str();
  app.add_option("--latency-us", latency_us, "--log: transmit-to-receive-stamp delay, us")
      ->capture_default_str();
  app.add_option("--jitter-us", jitter_us, "--log: uniform extra receive delay, us")
      ->capture_default_str();
  long long start_ns = -1;
  app.add_option("--start-ns", start_ns,
                 "--fd / --interface: CLOCK_MONOTONIC ns of scan time 0 (default: now + 0.05 s); "
                 "echosight-sim-video takes the same");
  app.add_option("--epoch", epoch, "--log: wall-clock seconds of scan time 0 (default: now)");
  app.add_option(
      "--fault", faults,
      "NAME@SECONDS[:ARG], repeatable. NAME: bad_crc, repeat_counter, skip_counter, short_dlc,\n"
      "unknown_id, error_frame (ARG frames, default 1); bus_off, silence (ARG us, default\n"
      "500000); clock_step (ARG us, default 100000, may be negative)");
  ECHOSIGHT_CLI_PARSE(app, argc, argv);
  const int outputs = (!log_path.empty()) + (fd >= 0) + (!iface.empty());
  if (outputs != 1) {
    std::fprintf(stderr, "echosight-bridge-sim: give exactly one of --log, --fd, --interface\n");
    return 2;
  }
  ConfigResult cr = load_config(config_path);
  if (!cr.errors.empty()) {
    for (const auto& e : cr.errors) std::fprintf(stderr, "echosight-bridge-sim: %s\n", e.c_str());
    return 2;
  }
  try {
    SimConfig sc = sim_config_for(cr.config);
    if (pose_rate > 0) sc.pose_rate_hz = pose_rate;
    BridgeSimOptions o;
    o.sim = Simulation::create(sc);
    o.bridge.pose_rate_hz = static_cast<int>(sc.pose_rate_hz);
    o.bridge.fd_pose = can_fd;
    o.drift_ppm = drift_ppm;
    o.duration_s = duration;
    for (const std::string& s : faults) {
      ScheduledFault f;
      std::string err;
      if (!parse_scheduled_fault(s, &f, &err)) {
        std::fprintf(stderr, "echosight-bridge-sim: --fault %s\n", err.c_str());
        return 2;
      }
      o.faults.push_back(f);
    }
    BridgeSim sim(o);
    std::uint64_t n = 0;
    if (!log_path.empty()) {
      std::FILE* out = log_path == "-" ? stdout : std::fopen(log_path.c_str(), "w");
      if (out == nullptr) {
        std::fprintf(stderr, "echosight-bridge-sim: %s: cannot write\n", log_path.c_str());
        return 1;
      }
      CandumpWriteOptions w;
      if (epoch < 0) {
        timespec ts{};
        clock_gettime(CLOCK_REALTIME, &ts);
        epoch = static_cast<double>(ts.tv_sec);
      }
      w.epoch_ns = static_cast<TimeNs>(epoch * 1e9);
      w.latency_us = latency_us;
      w.jitter_us = jitter_us;
      n = write_candump(&sim, out, w);
      if (out != stdout) std::fclose(out);
    } else {
      int sock = fd;
      if (!iface.empty()) {
        std::string err;
        sock = SocketCan::open_interface(iface, &err, /*as_bridge=*/true);
        if (sock < 0) {
          std::fprintf(stderr, "echosight-bridge-sim: %s\n", err.c_str());
          return 1;
        }
      }
      n = play_fd(&sim, sock, start_ns >= 0 ? start_ns : monotonic_ns() + 50'000'000, nullptr);
      ::close(sock);
    }
    std::fprintf(stderr, "echosight-bridge-sim: %llu frames, %llu poses, scan of %.1f s\n",
                 static_cast<unsigned long long>(n),
                 static_cast<unsigned long long>(sim.core().poses_sent()), o.sim->duration_s());
  } catch (const std::exception& e) {
    std::fprintf(stderr, "echosight-bridge-sim: %s\n", e.what());
    return 1;
  }
  return 0;
}
