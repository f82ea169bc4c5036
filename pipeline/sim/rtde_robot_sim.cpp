#include "pipeline/sim/rtde_robot_sim.h"

#include <arpa/inet.h>
#include <errno.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <stdexcept>
#include <string_view>

#include "pipeline/geometry/rigid.h"
#include "pipeline/sources/rtde/rotation_vector.h"

namespace echosight {

RtdeRobotSim::RtdeRobotSim(const RtdeRobotSimOptions& options) : opt_(options) {
  if (!opt_.sim) throw std::runtime_error("RtdeRobotSim: no simulation to play");
  listen_fd_ = ::socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);
  int one = 1;
  ::setsockopt(listen_fd_, SOL_SOCKET, SO_REUSEADDR, &one, sizeof one);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_port = htons(static_cast<std::uint16_t>(opt_.port));
  if (::inet_pton(AF_INET, opt_.bind.c_str(), &a.sin_addr) != 1 ||
      ::bind(listen_fd_, reinterpret_cast<sockaddr*>(&a), sizeof a) != 0 ||
      ::listen(listen_fd_, 2) != 0) {
    const std::string e = std::strerror(errno);
    ::close(listen_fd_);
    throw std::runtime_error("RtdeRobotSim: cannot listen on " + opt_.bind + ":" +
                             std::to_string(opt_.port) + ": " + e);
  }
  socklen_t len = sizeof a;
  ::getsockname(listen_fd_, reinterpret_cast<sockaddr*>(&a), &len);
  port_ = ntohs(a.sin_port);
}

RtdeRobotSim::~RtdeRobotSim() {
  stop();
  if (listen_fd_ >= 0) ::close(listen_fd_);
}

double RtdeRobotSim::rate_hz() const { return opt_.version.major >= 5 ? 500.0 : 125.0; }

void RtdeRobotSim::start() {
  running_.store(true);
  thread_ = std::thread([this] { run(); });
}

void RtdeRobotSim::stop() {
  running_.store(false);
  if (thread_.joinable()) thread_.join();
  close_client();
}

void RtdeRobotSim::close_client() {
  if (client_ >= 0) ::close(client_);
  client_ = -1;
  streaming_.store(false);
  reader_.clear();
}

bool RtdeRobotSim::send_all(const std::uint8_t* p, std::size_t n) {
  while (n > 0) {
    const ssize_t w = ::send(client_, p, n, MSG_NOSIGNAL);
    if (w < 0 && errno == EINTR) continue;
    if (w < 0 && (errno == EAGAIN || errno == EWOULDBLOCK)) {
      pollfd pf{client_, POLLOUT, 0};
      if (::poll(&pf, 1, 500) <= 0) return false;  // a client that stopped reading is dropped
      continue;
    }
    if (w <= 0) return false;
    p += w;
    n -= static_cast<std::size_t>(w);
  }
  return true;
}

void RtdeRobotSim::serve_requests() {
  std::uint8_t out[rtde::kMaxPacketSize];
  rtde::PacketView p;
  for (;;) {
    const rtde::RtdeParseError e = reader_.next(&p);
    if (e == rtde::RtdeParseError::kNeedMore) return;
    if (e != rtde::RtdeParseError::kNone) continue;
    std::size_t n = 0;
    switch (p.type) {
      case rtde::kRequestProtocolVersion: {
        std::uint16_t v = 0;
        const bool ok =
            rtde::decode_u16(p, &v) && v == rtde::kProtocolVersion && !refuse_protocol_.load();
        n = rtde::encode_accepted(out, sizeof out, rtde::kRequestProtocolVersion, ok);
        break;
      }
      case rtde::kGetUrcontrolVersion:
        n = rtde::encode_controller_version(out, sizeof out, opt_.version);
        break;
      case rtde::kSetupOutputs: {
        double freq = 0;
        std::string_view names;
        if (!rtde::decode_setup_outputs(p, &freq, &names)) break;
        rate_ = rate_hz();
        if (freq > 0 && freq < rate_) rate_ = freq;
        char types[rtde::kMaxPacketSize];
        std::size_t tl = 0;
        bool all = true;
        field_count_ = values_per_package_ = 0;
        std::size_t start = 0;
        while (start <= names.size() && field_count_ < 64) {
          std::size_t c = names.find(',', start);
          if (c == std::string_view::npos) c = names.size();
          const std::string_view nm = names.substr(start, c - start);
          std::string_view type = "VECTOR6D";
          Field f = Field::kZero6;
          if (nm == "timestamp")
            f = Field::kTimestamp, type = "DOUBLE";
          else if (nm == "actual_TCP_pose")
            f = Field::kTcpPose;
          else if (nm == "actual_q")
            f = Field::kQ;
          else if (nm == "target_q" || nm == "actual_qd" || nm == "actual_TCP_speed")
            f = Field::kZero6;
          else if (nm == "speed_scaling")
            f = Field::kZero1, type = "DOUBLE";
          else
            type = "NOT_FOUND", all = false;
          fields_[field_count_++] = f;
          values_per_package_ += (f == Field::kTimestamp || f == Field::kZero1) ? 1 : 6;
          if (tl + type.size() + 1 < sizeof types) {
            if (tl) types[tl++] = ',';
            std::memcpy(types + tl, type.data(), type.size());
            tl += type.size();
          }
          start = c + 1;
        }
        if (!all) field_count_ = 0;
        n = rtde::encode_setup_outputs_reply(out, sizeof out, all ? 1 : 0,
                                             std::string_view(types, tl));
        break;
      }
      case rtde::kStart: {
        const bool ok = field_count_ > 0;
        n = rtde::encode_accepted(out, sizeof out, rtde::kStart, ok);
        if (ok) {
          const TimeNs now = monotonic_ns();
          if (origin_ns_ < 0) origin_ns_ = now;
          // The controller clock ran on while nobody listened: the next tick from now.
          const double period_ns = 1e9 / rate_;
          next_tick_ = static_cast<std::uint64_t>(
              std::ceil(static_cast<double>(now - origin_ns_) / period_ns));
          streaming_.store(true);
        }
        break;
      }
      case rtde::kPause:
        streaming_.store(false);
        n = rtde::encode_accepted(out, sizeof out, rtde::kPause, true);
        break;
      default:
        break;  // inputs are not simulated; other packets are ignored
    }
    if (n && !send_all(out, n)) {
      close_client();
      return;
    }
  }
}

TimeNs RtdeRobotSim::tick_ns(std::uint64_t k) const {
  return origin_ns_ + static_cast<TimeNs>(std::llround(static_cast<double>(k) * 1e9 / rate_));
}

void RtdeRobotSim::send_package(TimeNs now) {
  const double period_ns = 1e9 / rate_;
  const std::uint64_t k = next_tick_++;
  if (const TimeNs s = stall_ns_.exchange(0); s > 0) stall_until_ = now + s;
  if (now < stall_until_) return;  // stalled: the controller clock runs on, nothing is sent
  if (fault_disconnect_.exchange(false)) {
    close_client();
    return;
  }
  std::uint8_t b[rtde::kMaxPacketSize];
  if (const int g = garbage_bytes_.exchange(0); g > 0) {
    for (int i = 0; i < g; ++i) {
      garbage_seed_ ^= garbage_seed_ << 13;
      garbage_seed_ ^= garbage_seed_ >> 7;
      garbage_seed_ ^= garbage_seed_ << 17;
      std::uint8_t byte = static_cast<std::uint8_t>(garbage_seed_);
      if (!send_all(&byte, 1)) return close_client();
    }
  }
  if (oversized_.exchange(false)) {
    // A header announcing 60000 bytes of data package, then the bytes: framing stays intact.
    std::uint8_t big[4096] = {};
    rtde::put_u16(big, 60000);
    big[2] = rtde::kDataPackage;
    std::size_t left = 60000;
    while (left > 0) {
      const std::size_t n = std::min(left, sizeof big);
      if (!send_all(big, n)) return close_client();
      std::memset(big, 0, 3);
      left -= n;
    }
  }
  // Controller time of package k is exact (k / rate): it is the trajectory's scan time.
  const TimeNs t_ns = static_cast<TimeNs>(std::llround(static_cast<double>(k) * period_ns));
  const double t = seconds_from_ns(t_ns);
  const Simulation& sim = *opt_.sim;
  const Eigen::Isometry3d pose = sim.trajectory().flange_to_base(std::min(t, sim.duration_s()));
  double pos[3], q[4], rv[3];
  to_arrays(pose, pos, q);
  quaternion_to_rotation_vector(q, rv);
  double v[6 * 64];
  int j = 0;
  for (int i = 0; i < field_count_; ++i) {
    switch (fields_[i]) {
      case Field::kTimestamp:
        v[j++] = t;
        break;
      case Field::kTcpPose:
        for (int a = 0; a < 3; ++a) v[j++] = pos[a];
        for (int a = 0; a < 3; ++a) v[j++] = rv[a];
        break;
      case Field::kQ:  // not a real inverse kinematics: diagnostics only
        for (int a = 0; a < 6; ++a) v[j++] = 0.1 * a;
        break;
      case Field::kZero6:
        for (int a = 0; a < 6; ++a) v[j++] = 0;
        break;
      case Field::kZero1:
        v[j++] = 0;
        break;
    }
  }
  const std::size_t n = rtde::encode_data_package(b, sizeof b, 1, v, static_cast<std::size_t>(j));
  if (!send_all(b, n)) return close_client();
  packages_sent_.fetch_add(1);
  if (const TimeNs late = now - tick_ns(k); late > static_cast<TimeNs>(period_ns)) {
    packages_late_.fetch_add(1);
    if (late > worst_late_ns_.load()) worst_late_ns_.store(late);
  }
}

void RtdeRobotSim::run() {
  while (running_.load()) {
    if (client_ < 0) {
      pollfd pf{listen_fd_, POLLIN, 0};
      if (::poll(&pf, 1, 20) == 1) {
        client_ = ::accept4(listen_fd_, nullptr, nullptr, SOCK_NONBLOCK | SOCK_CLOEXEC);
        if (client_ >= 0) {
          int one = 1;
          ::setsockopt(client_, IPPROTO_TCP, TCP_NODELAY, &one, sizeof one);
          reader_.clear();
          clients_.fetch_add(1);
        }
      }
      continue;
    }
    const TimeNs now = monotonic_ns();
    const TimeNs tick = tick_ns(next_tick_);
    int wait_ms = 20;
    if (streaming_.load())
      wait_ms = static_cast<int>(std::clamp<TimeNs>((tick - now) / 1'000'000 - 1, 0, 20));
    pollfd pf{client_, POLLIN, 0};
    if (::poll(&pf, 1, wait_ms) == 1) {
      std::uint8_t* dst = reader_.write_ptr();
      const ssize_t n = ::recv(client_, dst, reader_.write_space(), MSG_DONTWAIT);
      if (n == 0 || (n < 0 && errno != EAGAIN && errno != EINTR)) {
        close_client();
        continue;
      }
      if (n > 0) {
        reader_.commit(static_cast<std::size_t>(n));
        serve_requests();
      }
      continue;
    }
    if (!streaming_.load() || client_ < 0) continue;
    // Sleep the last stretch exactly so package k leaves at its tick.
    const TimeNs t2 = tick_ns(next_tick_);
    if (t2 - monotonic_ns() > 2'000'000) continue;
    timespec ts{static_cast<time_t>(t2 / kNsPerSecond), static_cast<long>(t2 % kNsPerSecond)};
    while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr) == EINTR) {
    }
    if (const TimeNs late = oversleep_ns_.exchange(0); late > 0) {
      const timespec d{static_cast<time_t>(late / kNsPerSecond),
                       static_cast<long>(late % kNsPerSecond)};
      while (clock_nanosleep(CLOCK_MONOTONIC, 0, &d, nullptr) == EINTR) {
      }
    }
    const TimeNs sent = monotonic_ns();
    // Behind (the thread woke late): the missed packages go out now, one per pass of this loop
    // (requests are still read between them). Further behind than catch_up_s: skip to now.
    const double period_ns = 1e9 / rate_;
    const auto due = static_cast<std::uint64_t>(static_cast<double>(sent - origin_ns_) / period_ns);
    if (static_cast<double>(due - std::min(due, next_tick_)) * period_ns > opt_.catch_up_s * 1e9) {
      ticks_skipped_.fetch_add(due - next_tick_);
      next_tick_ = due;
    }
    send_package(sent);
  }
}

}  // namespace echosight
