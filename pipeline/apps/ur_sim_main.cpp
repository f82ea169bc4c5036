// echosight-ur-sim: the RTDE robot simulator as a program. Serves RTDE on HOST:PORT (default
// 127.0.0.1:30004) and plays the simulated scan's trajectory of a config's [sim] table (or the
// built-in one), so `echosightd --pose-source rtde://127.0.0.1` can be tried without a robot.
// The controller clock starts at the first client's START (see rtde_robot_sim.h).
#include <signal.h>

#include <cstdio>

#include "pipeline/cli/cli_app.h"
#include "pipeline/config/config.h"
#include "pipeline/sim/rtde_robot_sim.h"

using namespace echosight;

int main(int argc, char** argv) {
  cli::App app{
      "echosight-ur-sim: a Universal Robots RTDE server playing echosight's simulated scan"};
  std::string config_path, bind = "127.0.0.1";
  int port = 30004;
  bool e_series = false;
  app.add_option("--config", config_path,
                 "echosightd config whose [sim] table and rig define the scan")
      ->check(cli::ExistingFile);
  app.add_option("--bind", bind, "address to listen on")->capture_default_str();
  app.add_option("--port", port, "TCP port")->capture_default_str();
  app.add_flag("--e-series", e_series,
               "report an e-Series controller (500 Hz) instead of CB3 (125 Hz)");
  ECHOSIGHT_CLI_PARSE(app, argc, argv);

  ConfigResult cr = load_config(config_path);
  if (!cr.errors.empty()) {
    for (const auto& e : cr.errors) std::fprintf(stderr, "echosight-ur-sim: %s\n", e.c_str());
    return 2;
  }
  sigset_t sigs;
  sigemptyset(&sigs);
  sigaddset(&sigs, SIGINT);
  sigaddset(&sigs, SIGTERM);
  pthread_sigmask(SIG_BLOCK, &sigs, nullptr);
  try {
    RtdeRobotSimOptions o;
    o.sim = Simulation::create(sim_config_for(cr.config));
    o.bind = bind;
    o.port = port;
    if (e_series) o.version = {5, 15, 0, 0};
    RtdeRobotSim sim(o);
    sim.start();
    std::fprintf(stderr, "echosight-ur-sim: RTDE on %s:%d, %.0f Hz, scan of %.1f s; Ctrl-C stops\n",
                 bind.c_str(), sim.port(), sim.rate_hz(), o.sim->duration_s());
    int sig = 0;
    sigwait(&sigs, &sig);
    sim.stop();
    std::fprintf(stderr,
                 "echosight-ur-sim: sent %llu packages to %llu client(s); %llu sent late (worst "
                 "%.1f ms), %llu ticks skipped\n",
                 static_cast<unsigned long long>(sim.packages_sent()),
                 static_cast<unsigned long long>(sim.clients_accepted()),
                 static_cast<unsigned long long>(sim.packages_late()), sim.worst_late_s() * 1e3,
                 static_cast<unsigned long long>(sim.ticks_skipped()));
  } catch (const std::exception& e) {
    std::fprintf(stderr, "echosight-ur-sim: %s\n", e.what());
    return 1;
  }
  return 0;
}
