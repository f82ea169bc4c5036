// ServiceNotifier's schedule on a simulated clock: the test drives tick() with made-up times and
// stage heartbeats, as echosightd's main loop does every 100 ms, and reads what it sent from the
// datagram socket systemd would bind (NOTIFY_SOCKET). sd_notify sends before tick() returns, so
// each tick's messages are already queued when the test looks: nothing here depends on the
// machine's speed. The real daemon's wiring (READY once the pipeline runs, pings, the ping
// withheld for a hung stage) is Watchdog.* (watchdog_test.cpp); the rig's real-time ping gaps
// are the soak's `watchdog_never_trips` (docs/hil-soak.md).
#include "pipeline/service/service_notifier.h"

#include <gtest/gtest.h>

#include <cstdlib>
#include <string>
#include <vector>

#include "tests/dds/child_process.h"
#include "tests/dds/notify_socket.h"

using namespace echosight;

namespace {

constexpr TimeNs kMs = 1'000'000;

// The socket systemd binds for a Type=notify service, with WATCHDOG_USEC set as WatchdogSec
// sets it. Construct before the ServiceNotifier (it reads WATCHDOG_USEC once).
class FakeSystemd {
 public:
  FakeSystemd(const std::string& path, const char* watchdog_usec) : socket_(path) {
    ::setenv("NOTIFY_SOCKET", path.c_str(), 1);
    ::unsetenv("WATCHDOG_PID");  // systemd's own check: the pings must come from this process
    if (watchdog_usec)
      ::setenv("WATCHDOG_USEC", watchdog_usec, 1);
    else
      ::unsetenv("WATCHDOG_USEC");
  }
  ~FakeSystemd() {
    ::unsetenv("NOTIFY_SOCKET");
    ::unsetenv("WATCHDOG_USEC");
  }
  bool ok() const { return socket_.ok(); }
  // Every line received since the last call: sd_notify has sent before tick() returns.
  std::vector<std::string> take() {
    std::vector<std::string> lines;
    for (std::vector<std::string> got; !(got = socket_.receive(/*wait=*/false)).empty();)
      lines.insert(lines.end(), got.begin(), got.end());
    return lines;
  }

 private:
  echosight::test::NotifySocket socket_;
};

// Three running stages whose heartbeats are `now` unless told otherwise.
PipelineStatusMsg status_at(TimeNs now) {
  PipelineStatusMsg s;
  s.stage_count = 3;
  const char* names[] = {"grabber", "echo_filter", "voxel_hash"};
  for (int i = 0; i < 3; ++i) {
    s.stages[i].name = names[i];
    s.stages[i].last_step_ns = now;
  }
  return s;
}

// A notifier (1 s stall limit) under a fake systemd with WatchdogSec = 2 s, ticked once at t0
// with every stage running: `first` is what that tick sent (READY=1 and the first ping).
struct StartedNotifier {
  StartedNotifier(const std::string& name, TimeNs t0)
      : systemd(echosight::test::fresh_dir(name) + "/notify.sock", "2000000") {
    notifier.tick(status_at(t0), t0);
    first = systemd.take();
  }
  FakeSystemd systemd;  // before the notifier, which reads WATCHDOG_USEC once
  ServiceNotifier notifier{1.0};
  std::vector<std::string> first;
};

int count(const std::vector<std::string>& lines, const std::string& what) {
  int n = 0;
  for (const std::string& l : lines) n += l == what;
  return n;
}

}  // namespace

TEST(ServiceNotifier, ReadyOnceEveryStageHasSteppedThenAPingEachHalfWatchdogPeriod) {
  FakeSystemd systemd(echosight::test::fresh_dir("notifier_ready") + "/notify.sock", "2000000");
  ASSERT_TRUE(systemd.ok());
  ServiceNotifier n(1.0);
  ASSERT_TRUE(n.watchdog_enabled());
  EXPECT_EQ(n.watchdog_period_ns(), 1000 * kMs);  // half of WATCHDOG_USEC

  const TimeNs t0 = 1'000'000 * kMs;
  PipelineStatusMsg s = status_at(t0);
  s.stages[1].last_step_ns = 0;  // one stage's thread has not stepped yet
  n.tick(s, t0);
  EXPECT_TRUE(systemd.take().empty()) << "nothing before every stage runs";

  // The main loop ticks every 100 ms for 5.05 s: READY and a ping at the first tick that sees
  // every stage running, then one ping at each period, none in between.
  std::vector<TimeNs> pings;
  int ready = 0;
  for (TimeNs t = t0 + 100 * kMs; t <= t0 + 5150 * kMs; t += 100 * kMs) {
    n.tick(status_at(t), t);
    const std::vector<std::string> got = systemd.take();
    ready += count(got, "READY=1");
    for (int i = 0; i < count(got, "WATCHDOG=1"); ++i) pings.push_back(t - t0);
  }
  EXPECT_EQ(ready, 1);
  const std::vector<TimeNs> expected = {100 * kMs,  1100 * kMs, 2100 * kMs,
                                        3100 * kMs, 4100 * kMs, 5100 * kMs};
  EXPECT_EQ(pings, expected);
}

TEST(ServiceNotifier, AStageStuckPastTheStallLimitWithholdsThePingsUntilItMovesAgain) {
  const TimeNs t0 = 2'000'000 * kMs;
  StartedNotifier r("notifier_stall", t0);
  ASSERT_TRUE(r.systemd.ok());
  ASSERT_EQ(count(r.first, "READY=1"), 1);
  EXPECT_EQ(count(r.first, "WATCHDOG=1"), 1);

  // echo_filter's last step is at t0 + 500 ms; the others keep stepping. The stall limit is 1 s:
  // at t0 + 1500 ms it is not yet stuck (age 1.0 s is not over the limit), at 1600 ms it is.
  const TimeNs hung_at = t0 + 500 * kMs;
  std::vector<TimeNs> pings;
  TimeNs stuck_reported = 0, recovered = 0;
  for (TimeNs t = t0 + 100 * kMs; t <= t0 + 6000 * kMs; t += 100 * kMs) {
    PipelineStatusMsg s = status_at(t);
    const bool hung = t > hung_at && t < t0 + 4000 * kMs;  // it moves again at 4.0 s
    if (hung) s.stages[1].last_step_ns = hung_at;
    r.notifier.tick(s, t);
    const std::vector<std::string> got = r.systemd.take();
    for (int i = 0; i < count(got, "WATCHDOG=1"); ++i) pings.push_back(t - t0);
    if (count(got, "STATUS=stage echo_filter stuck")) {
      EXPECT_EQ(stuck_reported, 0) << "the stall is reported once";
      stuck_reported = t - t0;
    }
    if (count(got, "STATUS=scanning")) recovered = t - t0;
  }
  EXPECT_EQ(stuck_reported, 1600 * kMs);
  EXPECT_EQ(recovered, 4000 * kMs);
  // A ping at 1.0 s (the stage was still within the limit), none while it was stuck (systemd's
  // WatchdogSec of 2 s would expire at 3.0 s and kill the service), then at once when it moves
  // again and each period after.
  const std::vector<TimeNs> expected = {1000 * kMs, 4000 * kMs, 5000 * kMs, 6000 * kMs};
  EXPECT_EQ(pings, expected);
}

TEST(ServiceNotifier, FinishedAndUnwatchedStagesAreNeverStuck) {
  const TimeNs t0 = 3'000'000 * kMs;
  StartedNotifier r("notifier_finished", t0);
  ASSERT_TRUE(r.systemd.ok());
  int pings = 0, stuck = 0;
  for (TimeNs t = t0 + 100 * kMs; t <= t0 + 5000 * kMs; t += 100 * kMs) {
    PipelineStatusMsg s = status_at(t);
    s.stages[0].last_step_ns = t0;  // the grabber has finished its source long ago
    s.stages[0].finished = true;
    s.stages[2].last_step_ns = t0;  // a stage the stall detector is told not to watch
    s.stages[2].watched = false;
    r.notifier.tick(s, t);
    for (const std::string& l : r.systemd.take()) {
      pings += l == "WATCHDOG=1";
      stuck += l.rfind("STATUS=stage", 0) == 0;
    }
  }
  EXPECT_EQ(stuck, 0);
  EXPECT_EQ(pings, 5);
}

TEST(ServiceNotifier, WithoutWatchdogUsecNoPingsAndWithoutNotifySocketNothing) {
  {
    FakeSystemd systemd(echosight::test::fresh_dir("notifier_nowd") + "/notify.sock", nullptr);
    ASSERT_TRUE(systemd.ok());
    ServiceNotifier n(1.0);
    EXPECT_FALSE(n.watchdog_enabled());
    const TimeNs t0 = 4'000'000 * kMs;
    int ready = 0, pings = 0;
    for (TimeNs t = t0; t <= t0 + 3000 * kMs; t += 100 * kMs) {
      n.tick(status_at(t), t);
      for (const std::string& l : systemd.take()) {
        ready += l == "READY=1";
        pings += l == "WATCHDOG=1";
      }
    }
    n.stopping();
    const std::vector<std::string> last = systemd.take();
    EXPECT_EQ(ready, 1);
    EXPECT_EQ(pings, 0);
    EXPECT_EQ(count(last, "STOPPING=1"), 1);
  }
  // Not started by systemd: every call is a no-op (and nothing fails).
  ASSERT_EQ(std::getenv("NOTIFY_SOCKET"), nullptr);
  ServiceNotifier n(1.0);
  EXPECT_FALSE(n.watchdog_enabled());
  n.tick(status_at(kMs), kMs);
  n.stopping();
}
