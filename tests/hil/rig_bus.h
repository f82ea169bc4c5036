#pragma once
// The parts of the rig that stand in for hardware and for systemd:
// - CanBusRelay: the CAN bus between the bridge and the scanning computer. The bridge
//   simulator plays into one socketpair; the relay forwards each frame (SOCK_SEQPACKET keeps
//   frame boundaries; the daemon's socket stamps them on arrival) to the daemon's socketpair of
//   the moment, and the daemon's host commands back. While no daemon is attached (killed,
//   restarting) the bridge keeps sending and the frames are lost, as on a real bus.
// - NotifyListener: the NOTIFY_SOCKET systemd gives a Type=notify service; records READY=1,
//   WATCHDOG=1 and STATUS= with their arrival times.
#include <atomic>
#include <cstdint>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "pipeline/runtime/clock.h"

namespace echosight::hil {

class CanBusRelay {
 public:
  explicit CanBusRelay(int bridge_fd);  // takes ownership
  ~CanBusRelay();
  CanBusRelay(const CanBusRelay&) = delete;
  CanBusRelay& operator=(const CanBusRelay&) = delete;

  void attach_host(int host_fd);  // takes ownership; replaces the previous one
  void detach_host();
  bool bridge_ended() const { return bridge_ended_.load(); }
  std::uint64_t forwarded() const { return forwarded_.load(); }
  std::uint64_t lost_no_host() const { return lost_.load(); }

 private:
  void run();
  int bridge_fd_;
  int wake_fd_;
  std::mutex m_;
  int host_fd_ = -1;
  std::atomic<bool> stop_{false}, bridge_ended_{false};
  std::atomic<std::uint64_t> forwarded_{0}, lost_{0};
  std::thread thread_;
};

class NotifyListener {
 public:
  explicit NotifyListener(const std::string& socket_path);  // throws if it cannot bind
  ~NotifyListener();
  NotifyListener(const NotifyListener&) = delete;
  NotifyListener& operator=(const NotifyListener&) = delete;

  struct Event {
    TimeNs t_ns;
    std::string text;  // one assignment, e.g. "WATCHDOG=1"
  };
  std::vector<Event> events() const;
  TimeNs last_watchdog_ns() const { return last_watchdog_.load(); }
  TimeNs last_ready_ns() const { return last_ready_.load(); }

 private:
  void run();
  int fd_;
  std::string path_;
  std::atomic<bool> stop_{false};
  std::atomic<TimeNs> last_watchdog_{0}, last_ready_{0};
  mutable std::mutex m_;
  std::vector<Event> events_;
  std::thread thread_;
};

}  // namespace echosight::hil
