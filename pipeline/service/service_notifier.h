#pragma once
// ServiceNotifier: echosightd's side of systemd's notify protocol (sd_notify, libsystemd):
//   READY=1     once the pipeline runs (every stage thread has stepped at least once);
//   WATCHDOG=1  every WatchdogSec/2, but only while every stage is making progress: each stage
//               thread stamps a heartbeat after every step (and at least every idle wait, <= 20
//               ms), and a stage whose heartbeat is older than stall_timeout_s is stuck (in a
//               driver call, a deadlock, an endless loop). Then no ping is sent, systemd's
//               WatchdogSec expires, it kills the service (SIGABRT) and Restart=on-failure starts
//               it again. A busy stage steps continually, so it is never mistaken for a stuck one.
//   STATUS=...  a one-line status (and which stage is stuck);
//   STOPPING=1  when draining after SIGTERM.
// Without NOTIFY_SOCKET (not started by systemd) every call is a no-op; without WATCHDOG_USEC
// no pings are sent. Main thread only.
#include <string>

#include "pipeline/messages/pipeline_status_msg.h"

namespace echosight {

class ServiceNotifier {
 public:
  explicit ServiceNotifier(double stall_timeout_s);
  bool watchdog_enabled() const { return watchdog_period_ns_ > 0; }
  TimeNs watchdog_period_ns() const { return watchdog_period_ns_; }

  // Call from the main loop (every 100 ms or more often) with the status just sampled.
  void tick(const PipelineStatusMsg& status, TimeNs now);
  void stopping();

 private:
  TimeNs stall_ns_;
  TimeNs watchdog_period_ns_ = 0;  // half of WATCHDOG_USEC
  TimeNs next_ping_ns_ = 0;
  bool ready_ = false;
  const char* reported_stall_ = nullptr;  // the stalled stage's name (stable while running)
};

}  // namespace echosight
