#include "pipeline/service/service_notifier.h"

#include <systemd/sd-daemon.h>

#include <cinttypes>
#include <cstdio>

namespace echosight {

ServiceNotifier::ServiceNotifier(double stall_timeout_s)
    : stall_ns_(ns_from_seconds(stall_timeout_s)) {
  std::uint64_t usec = 0;
  if (sd_watchdog_enabled(0, &usec) > 0 && usec > 0)
    watchdog_period_ns_ = static_cast<TimeNs>(usec) * 500;
}

void ServiceNotifier::tick(const PipelineStatusMsg& p, TimeNs now) {
  if (!ready_) {
    if (!p.all_started()) return;
    ready_ = true;
    sd_notify(0, "READY=1\nSTATUS=scanning");
    next_ping_ns_ = now;
  }
  const StageStatusRow* row = p.stalled(now, stall_ns_);
  const char* stalled = row ? row->name : nullptr;
  if (stalled != reported_stall_) {
    if (stalled) {
      std::fprintf(
          stderr,
          "echosightd: stage %s made no progress for %.1f s: withholding the watchdog ping\n",
          stalled, seconds_from_ns(stall_ns_));
      sd_notifyf(0, "STATUS=stage %s stuck", stalled);
    } else {
      sd_notify(0, "STATUS=scanning");
    }
    reported_stall_ = stalled;
  }
  if (watchdog_period_ns_ > 0 && now >= next_ping_ns_ && stalled == nullptr) {
    sd_notify(0, "WATCHDOG=1");
    next_ping_ns_ = now + watchdog_period_ns_;
  }
}

void ServiceNotifier::stopping() { sd_notify(0, "STOPPING=1\nSTATUS=draining"); }

}  // namespace echosight
