#include "tests/hil/rig_bus.h"

#include <poll.h>
#include <sys/eventfd.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <sstream>
#include <stdexcept>

namespace echosight::hil {

CanBusRelay::CanBusRelay(int bridge_fd)
    : bridge_fd_(bridge_fd), wake_fd_(::eventfd(0, EFD_CLOEXEC | EFD_NONBLOCK)) {
  thread_ = std::thread([this] { run(); });
}

CanBusRelay::~CanBusRelay() {
  stop_ = true;
  const std::uint64_t one = 1;
  if (::write(wake_fd_, &one, sizeof one) < 0) {
  }
  thread_.join();
  detach_host();
  ::close(bridge_fd_);
  ::close(wake_fd_);
}

void CanBusRelay::attach_host(int host_fd) {
  {
    std::lock_guard<std::mutex> l(m_);
    if (host_fd_ >= 0) ::close(host_fd_);
    host_fd_ = host_fd;
  }
  const std::uint64_t one = 1;
  if (::write(wake_fd_, &one, sizeof one) < 0) {
  }
}

void CanBusRelay::detach_host() {
  std::lock_guard<std::mutex> l(m_);
  if (host_fd_ >= 0) ::close(host_fd_);
  host_fd_ = -1;
}

void CanBusRelay::run() {
  char buf[128];
  while (!stop_) {
    int host;
    {
      std::lock_guard<std::mutex> l(m_);
      host = host_fd_;
    }
    pollfd p[3] = {{bridge_fd_, POLLIN, 0}, {wake_fd_, POLLIN, 0}, {host, POLLIN, 0}};
    if (::poll(p, host >= 0 ? 3 : 2, 200) <= 0) continue;
    if (p[1].revents & POLLIN) {
      std::uint64_t v;
      if (::read(wake_fd_, &v, sizeof v) < 0) {
      }
      continue;  // the host may have changed
    }
    if (p[0].revents & (POLLIN | POLLHUP)) {
      const ssize_t n = ::recv(bridge_fd_, buf, sizeof buf, MSG_DONTWAIT);
      if (n == 0) {
        bridge_ended_ = true;
        std::lock_guard<std::mutex> l(m_);
        if (host_fd_ >= 0) ::shutdown(host_fd_, SHUT_RDWR);  // the bus went quiet for good
        return;
      }
      if (n > 0) {
        if (host >= 0 &&
            ::send(host, buf, static_cast<std::size_t>(n), MSG_DONTWAIT | MSG_NOSIGNAL) == n)
          forwarded_.fetch_add(1);
        else
          lost_.fetch_add(1);
      }
    }
    if (host >= 0 && (p[2].revents & (POLLIN | POLLHUP | POLLERR))) {
      const ssize_t n = ::recv(host, buf, sizeof buf, MSG_DONTWAIT);
      if (n > 0) {
        if (::send(bridge_fd_, buf, static_cast<std::size_t>(n), MSG_DONTWAIT | MSG_NOSIGNAL) < 0) {
        }
      } else if (n == 0 || (n < 0 && errno != EAGAIN)) {
        detach_host();  // the daemon went away
      }
    }
  }
}

NotifyListener::NotifyListener(const std::string& socket_path) : path_(socket_path) {
  fd_ = ::socket(AF_UNIX, SOCK_DGRAM | SOCK_CLOEXEC, 0);
  sockaddr_un a{};
  a.sun_family = AF_UNIX;
  if (socket_path.size() >= sizeof a.sun_path)
    throw std::runtime_error(socket_path + ": path too long for a unix socket");
  std::strncpy(a.sun_path, socket_path.c_str(), sizeof a.sun_path - 1);
  ::unlink(socket_path.c_str());
  if (fd_ < 0 || ::bind(fd_, reinterpret_cast<sockaddr*>(&a), sizeof a) != 0)
    throw std::runtime_error(socket_path + ": cannot bind the notify socket");
  thread_ = std::thread([this] { run(); });
}

NotifyListener::~NotifyListener() {
  stop_ = true;
  thread_.join();
  ::close(fd_);
  ::unlink(path_.c_str());
}

std::vector<NotifyListener::Event> NotifyListener::events() const {
  std::lock_guard<std::mutex> l(m_);
  return events_;
}

void NotifyListener::run() {
  char buf[4096];
  while (!stop_) {
    pollfd p{fd_, POLLIN, 0};
    if (::poll(&p, 1, 200) <= 0) continue;
    const ssize_t n = ::recv(fd_, buf, sizeof buf - 1, 0);
    if (n <= 0) continue;
    buf[n] = 0;
    const TimeNs now = monotonic_ns();
    std::istringstream in(buf);
    for (std::string line; std::getline(in, line);) {
      if (line == "WATCHDOG=1") {
        last_watchdog_ = now;
        continue;  // too many to keep; the report needs only the gaps (sampled by the harness)
      }
      if (line == "READY=1") last_ready_ = now;
      std::lock_guard<std::mutex> l(m_);
      events_.push_back({now, line});
    }
  }
}

}  // namespace echosight::hil
