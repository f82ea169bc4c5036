#pragma once
// The AF_UNIX datagram socket systemd binds for a Type=notify service (NOTIFY_SOCKET): what
// sd_notify sends to it, line by line (one datagram may carry several lines). For the tests of
// the notify protocol: the daemon's (watchdog_test.cpp) and the notifier's own
// (service_notifier_test.cpp).
#include <sys/socket.h>
#include <sys/un.h>
#include <unistd.h>

#include <cstdio>
#include <string>
#include <vector>

namespace echosight::test {

class NotifySocket {
 public:
  explicit NotifySocket(const std::string& path) : path_(path) {
    ::unlink(path.c_str());
    fd_ = ::socket(AF_UNIX, SOCK_DGRAM | SOCK_CLOEXEC, 0);
    sockaddr_un a{};
    a.sun_family = AF_UNIX;
    std::snprintf(a.sun_path, sizeof a.sun_path, "%s", path.c_str());
    ok_ = fd_ >= 0 && ::bind(fd_, reinterpret_cast<sockaddr*>(&a), sizeof a) == 0;
    timeval tv{0, 50'000};
    ::setsockopt(fd_, SOL_SOCKET, SO_RCVTIMEO, &tv, sizeof tv);
  }
  ~NotifySocket() {
    if (fd_ >= 0) ::close(fd_);
    ::unlink(path_.c_str());
  }
  NotifySocket(const NotifySocket&) = delete;
  NotifySocket& operator=(const NotifySocket&) = delete;
  bool ok() const { return ok_; }
  const std::string& path() const { return path_; }

  // The lines of the next datagram, waiting up to 50 ms for it (wait) or not at all; empty if
  // none came.
  std::vector<std::string> receive(bool wait) {
    std::vector<std::string> lines;
    char buf[4096];
    const ssize_t n = ::recv(fd_, buf, sizeof buf, wait ? 0 : MSG_DONTWAIT);
    if (n <= 0) return lines;
    const std::string text(buf, static_cast<std::size_t>(n));
    for (std::size_t start = 0; start < text.size();) {
      const std::size_t nl = text.find('\n', start);
      lines.push_back(text.substr(start, nl == std::string::npos ? nl : nl - start));
      if (nl == std::string::npos) break;
      start = nl + 1;
    }
    return lines;
  }

 private:
  std::string path_;
  int fd_ = -1;
  bool ok_ = false;
};

}  // namespace echosight::test
