// The systemd notify protocol as systemd speaks it: the test binds the AF_UNIX datagram socket
// systemd would (NOTIFY_SOCKET), sets WATCHDOG_USEC, and records what echosightd sends. READY=1
// once the pipeline runs; WATCHDOG=1 keeps coming while the pipeline is busy flat out; a stage
// made to hang (the ECHOSIGHT_TEST_HANG_STAGE hook) stops the pings, which is what trips
// systemd's WatchdogSec.
// These check the daemon's wiring by what arrives and in which order, not by when: the schedule
// itself (a ping each half period, the stall limit to the tick, recovery) is held on a simulated
// clock by ServiceNotifier.* (service_notifier_test.cpp), and the rig's real ping gaps, under
// systemd's 2 s, by the soak's `watchdog_never_trips` (docs/hil-soak.md).
#include <gtest/gtest.h>
#include <signal.h>

#include <chrono>
#include <fstream>

#include "tests/dds/child_process.h"
#include "tests/dds/notify_socket.h"

using namespace echosight::test;

namespace {

struct Message {
  double t_s;  // since the daemon was started
  std::string text;
};

// Collects what arrives on `ns` for `seconds`, each line stamped with its arrival.
void collect(NotifySocket& ns, double seconds, std::chrono::steady_clock::time_point t0,
             std::vector<Message>* out) {
  const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
  while (std::chrono::steady_clock::now() < end) {
    const std::vector<std::string> lines = ns.receive(/*wait=*/true);
    const double t = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    for (const std::string& l : lines) out->push_back({t, l});
  }
}

std::vector<double> times_of(const std::vector<Message>& m, const std::string& text) {
  std::vector<double> t;
  for (const auto& x : m)
    if (x.text == text) t.push_back(x.t_s);
  return t;
}

// 2 s watchdog: pings every 1 s; stall limit 1 s (margins for a loaded CI machine).
std::vector<std::string> notify_env(const std::string& sock) {
  return {"NOTIFY_SOCKET=" + sock, "WATCHDOG_USEC=2000000"};
}

}  // namespace

TEST(Watchdog, PingsWhileBusyAndStopsWhenAStageHangs) {
  const std::string dir = fresh_dir("watchdog");
  const std::string cfg = dir + "/daemon.toml";
  std::ofstream(cfg) << "[service]\nstall_timeout_s = 1.0\n";
  const std::string sock = dir + "/notify.sock";
  NotifySocket ns(sock);
  ASSERT_TRUE(ns.ok());
  auto env = notify_env(sock);
  env.push_back("ECHOSIGHT_TEST_HANG_STAGE=echo_filter:3");
  const auto t0 = std::chrono::steady_clock::now();
  ChildProcess daemon(
      {ECHOSIGHTD_PATH, "--config", cfg, "--out", dir + "/d", "--no-realtime", "-q"},
      dir + "/daemon.log", env);
  std::vector<Message> m;
  // Until the stall is reported (start-up is slower under sanitizers), then two watchdog periods.
  for (int i = 0; i < 60 && times_of(m, "STATUS=stage echo_filter stuck").empty(); ++i)
    collect(ns, 0.5, t0, &m);
  collect(ns, 3.0, t0, &m);
  const bool still_running = daemon.running();
  daemon.signal(SIGKILL);  // hung on purpose: systemd would kill it the same way
  daemon.wait(10);
  ASSERT_TRUE(still_running) << "a hung stage must not end the daemon by itself\n"
                             << slurp(dir + "/daemon.log");

  const auto ready = times_of(m, "READY=1");
  const auto pings = times_of(m, "WATCHDOG=1");
  const auto stuck = times_of(m, "STATUS=stage echo_filter stuck");
  ASSERT_EQ(ready.size(), 1u) << slurp(dir + "/daemon.log");
  std::string all;
  for (const auto& x : m) all += std::to_string(x.t_s) + " " + x.text + "\n";
  // (Another stage blocked behind the hung one may be named in between; the hung one comes first.)
  ASSERT_GE(stuck.size(), 1u) << all << slurp(dir + "/daemon.log");
  EXPECT_GT(stuck[0], ready[0]);
  // The hook fires 3 s after the pipeline starts (just before READY), and the pings come each
  // second while it is healthy (READY's own and at least two more); once the stall is reported,
  // none: three seconds of silence were collected after it, past systemd's 2 s WatchdogSec.
  std::size_t healthy = 0;
  for (double t : pings) {
    EXPECT_LT(t, stuck[0]) << "ping after the stage hung\n" << all;
    healthy += t < stuck[0];
  }
  EXPECT_GE(healthy, 3u) << "pings while the pipeline runs\n" << all << slurp(dir + "/daemon.log");
  EXPECT_NE(slurp(dir + "/daemon.log").find("echo_filter made no progress"), std::string::npos)
      << slurp(dir + "/daemon.log");
}

TEST(Watchdog, KeepsPingingWhileTheStagesAreBusyFlatOut) {
  const std::string dir = fresh_dir("watchdog_busy");
  const std::string cfg = dir + "/daemon.toml";
  std::ofstream(cfg) << "[service]\nstall_timeout_s = 1.0\n";
  const std::string sock = dir + "/notify.sock";
  NotifySocket ns(sock);
  ASSERT_TRUE(ns.ok());
  const auto t0 = std::chrono::steady_clock::now();
  // --fast: every stage as busy as it can be, for the whole window.
  ChildProcess daemon(
      {ECHOSIGHTD_PATH, "--config", cfg, "--out", dir + "/d", "--fast", "--duration", "6", "-q"},
      dir + "/daemon.log", notify_env(sock));
  std::vector<Message> m;
  // The whole run (6 s once the pipeline runs), however long its start-up takes.
  for (int i = 0; i < 120 && daemon.running(); ++i) collect(ns, 0.5, t0, &m);
  EXPECT_EQ(daemon.wait(60), 0) << slurp(dir + "/daemon.log");
  collect(ns, 0.2, t0, &m);
  const auto ready = times_of(m, "READY=1");
  const auto pings = times_of(m, "WATCHDOG=1");
  ASSERT_EQ(ready.size(), 1u) << slurp(dir + "/daemon.log");
  // A busy stage steps continually, so none is taken for a stuck one: the pings keep coming
  // (one a second over the 6 s: READY's own and at least four more) and no stall is reported.
  EXPECT_GE(pings.size(), 5u) << slurp(dir + "/daemon.log");
  for (const Message& x : m)
    EXPECT_NE(x.text.rfind("STATUS=stage", 0), 0u) << x.t_s << " s: " << x.text;
}
