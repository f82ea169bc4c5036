#include "pipeline/sources/rtde/rtde_pose_source.h"

#include <arpa/inet.h>
#include <errno.h>
#include <fcntl.h>
#include <netdb.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cmath>
#include <cstdarg>
#include <cstdio>
#include <cstring>
#include <stdexcept>
#include <string_view>
#include <vector>

#include "pipeline/sources/rtde/rotation_vector.h"

namespace echosight {

namespace {

constexpr std::string_view kRecipe = "timestamp,actual_TCP_pose,actual_q";

std::vector<std::string_view> split(std::string_view s) {
  std::vector<std::string_view> out;
  std::size_t start = 0;
  for (;;) {
    const std::size_t c = s.find(',', start);
    out.push_back(s.substr(start, c == std::string_view::npos ? s.npos : c - start));
    if (c == std::string_view::npos) break;
    start = c + 1;
  }
  return out;
}

TimeNs realtime_ns() noexcept {
  timespec ts{};
  clock_gettime(CLOCK_REALTIME, &ts);
  return static_cast<TimeNs>(ts.tv_sec) * kNsPerSecond + ts.tv_nsec;
}

}  // namespace

RtdePoseSource::RtdePoseSource(const RtdeOptions& options,
                               const ClockOffsetEstimator::Params& clock)
    : opt_(options), clock_(clock), backlog_(new Held[kBacklog]) {}

RtdePoseSource::~RtdePoseSource() {
  if (fd_ >= 0) {
    std::uint8_t b[8];
    send_all(b, rtde::encode_empty(b, sizeof b, rtde::kPause));  // polite: stop the stream
    ::close(fd_);
  }
}

std::string RtdePoseSource::address() const {
  return "rtde://" + opt_.host + ":" + std::to_string(opt_.port);
}

void RtdePoseSource::set_error(const char* fmt, ...) noexcept {
  va_list ap;
  va_start(ap, fmt);
  std::vsnprintf(last_error_, sizeof last_error_, fmt, ap);
  va_end(ap);
}

bool RtdePoseSource::send_all(const std::uint8_t* p, std::size_t n) noexcept {
  if (n == 0) return false;
  while (n > 0) {
    const ssize_t w = ::send(fd_, p, n, MSG_NOSIGNAL);
    if (w < 0 && errno == EINTR) continue;
    if (w < 0 && (errno == EAGAIN || errno == EWOULDBLOCK)) {
      pollfd pf{fd_, POLLOUT, 0};
      if (::poll(&pf, 1, 200) <= 0) return false;
      continue;
    }
    if (w <= 0) return false;
    p += w;
    n -= static_cast<std::size_t>(w);
  }
  return true;
}

void RtdePoseSource::connect() {
  std::string err;
  const bool ok = open_and_handshake(&err);
  count_connect(ok, err);
}

// connect() / connect_fd(): counted either way, and a failure thrown with the address.
void RtdePoseSource::count_connect(bool ok, const std::string& err) {
  if (!ok) {
    counters_.connect_failures.fetch_add(1, std::memory_order_relaxed);
    throw std::runtime_error("poses " + address() + ": " + err);
  }
  counters_.connects.fetch_add(1, std::memory_order_relaxed);
}

bool RtdePoseSource::open_and_handshake(std::string* err) {
  const TimeNs deadline = monotonic_ns() + ns_from_seconds(opt_.connect_timeout_s);
  addrinfo hints{};
  hints.ai_family = AF_UNSPEC;
  hints.ai_socktype = SOCK_STREAM;
  addrinfo* res = nullptr;
  const std::string port = std::to_string(opt_.port);
  if (const int g = ::getaddrinfo(opt_.host.c_str(), port.c_str(), &hints, &res); g != 0) {
    *err = std::string("cannot resolve host: ") + gai_strerror(g);
    return false;
  }
  int fd = -1;
  std::string why = "no address";
  for (addrinfo* a = res; a && fd < 0; a = a->ai_next) {
    fd = ::socket(a->ai_family, a->ai_socktype | SOCK_NONBLOCK | SOCK_CLOEXEC, a->ai_protocol);
    if (fd < 0) continue;
    int rc = ::connect(fd, a->ai_addr, a->ai_addrlen);
    if (rc < 0 && errno == EINPROGRESS) {
      pollfd pf{fd, POLLOUT, 0};
      const int ms = static_cast<int>(std::max<TimeNs>(0, deadline - monotonic_ns()) / 1'000'000);
      rc = ::poll(&pf, 1, ms) == 1 ? 0 : -1;
      int so = rc == 0 ? 0 : ETIMEDOUT;
      socklen_t len = sizeof so;
      if (rc == 0) ::getsockopt(fd, SOL_SOCKET, SO_ERROR, &so, &len);
      errno = so;
      rc = so == 0 ? 0 : -1;
    }
    if (rc < 0) {
      why = std::string("connect: ") + std::strerror(errno) +
            " (is the controller on, its IP right, and RTDE allowed? see docs/ur-rtde.md)";
      ::close(fd);
      fd = -1;
    }
  }
  ::freeaddrinfo(res);
  if (fd < 0) {
    *err = why;
    return false;
  }
  return start_on(fd, err);
}

void RtdePoseSource::connect_fd(int fd) {
  const int flags = ::fcntl(fd, F_GETFL);
  if (flags >= 0) ::fcntl(fd, F_SETFL, flags | O_NONBLOCK);
  std::string err;
  const bool ok = start_on(fd, &err);
  count_connect(ok, err);
}

bool RtdePoseSource::start_on(int fd, std::string* err) {
  int one = 1;
  ::setsockopt(fd, IPPROTO_TCP, TCP_NODELAY, &one, sizeof one);  // (fails harmlessly off TCP)
  // Kernel receive times: the moment the bytes arrived, not when the pose thread polled.
  ::setsockopt(fd, SOL_SOCKET, SO_TIMESTAMPNS, &one, sizeof one);
  fd_ = fd;
  reader_.clear();
  if (!handshake(err)) {
    ::close(fd_);
    fd_ = -1;
    return false;
  }
  last_data_ns_ = monotonic_ns();
  return true;
}

bool RtdePoseSource::wait_reply(std::uint8_t type, rtde::PacketView* out, TimeNs deadline,
                                std::string* error) {
  for (;;) {
    const TimeNs left = deadline - monotonic_ns();
    if (left <= 0) {
      *error = std::string("no reply to '") + static_cast<char>(type) + "' within " +
               std::to_string(opt_.connect_timeout_s) + " s (is this an RTDE port?)";
      return false;
    }
    const Poll r = poll_packet(out, static_cast<int>(std::min<TimeNs>(left / 1'000'000 + 1, 50)));
    if (r == Poll::kLost) {
      *error = std::string("connection lost during the handshake: ") + last_error_;
      return false;
    }
    if (r != Poll::kPacket) continue;
    if (out->type == type) return true;
    if (out->type == rtde::kTextMessage) {
      rtde::TextMessage m;
      if (rtde::decode_text_message(*out, &m)) {
        counters_.text_messages.fetch_add(1, std::memory_order_relaxed);
        set_error("controller says (%.*s, level %d): %.*s", static_cast<int>(m.source.size()),
                  m.source.data(), m.level, static_cast<int>(m.message.size()), m.message.data());
      }
    }
  }
}

bool RtdePoseSource::handshake(std::string* err) {
  const TimeNs deadline = monotonic_ns() + ns_from_seconds(opt_.connect_timeout_s);
  std::uint8_t b[rtde::kMaxPacketSize];
  rtde::PacketView p;

  if (!send_all(b, rtde::encode_request_protocol_version(b, sizeof b, rtde::kProtocolVersion)) ||
      !wait_reply(rtde::kRequestProtocolVersion, &p, deadline, err))
    return err->empty() ? (*err = "send failed", false) : false;
  std::uint8_t ok = 0;
  if (!rtde::decode_u8(p, &ok) || !ok) {
    *err =
        "controller refused RTDE protocol version 2 (controller software too old: RTDE v2 "
        "needs CB3 3.4+ or e-Series)";
    return false;
  }

  if (!send_all(b, rtde::encode_empty(b, sizeof b, rtde::kGetUrcontrolVersion)) ||
      !wait_reply(rtde::kGetUrcontrolVersion, &p, deadline, err))
    return err->empty() ? (*err = "send failed", false) : false;
  if (!rtde::decode_controller_version(p, &version_)) {
    *err = "malformed controller version reply";
    return false;
  }
  if (opt_.frequency_hz > 0)
    frequency_ = opt_.frequency_hz;
  else if (version_.major == 3)
    frequency_ = 125.0;
  else if (version_.major >= 5)
    frequency_ = 500.0;
  else {
    *err = "unsupported controller version " + std::to_string(version_.major) + "." +
           std::to_string(version_.minor) + " (expected CB3 3.x or e-Series 5.x)";
    return false;
  }

  std::string names(kRecipe);
  if (!opt_.extra_outputs.empty()) names += "," + opt_.extra_outputs;
  if (!send_all(b, rtde::encode_setup_outputs(b, sizeof b, frequency_, names)) ||
      !wait_reply(rtde::kSetupOutputs, &p, deadline, err))
    return err->empty() ? (*err = "send failed", false) : false;
  std::string_view types_sv;
  if (!rtde::decode_setup_outputs_reply(p, &recipe_id_, &types_sv)) {
    *err = "malformed output setup reply";
    return false;
  }
  const std::string types(types_sv);
  const auto tv = split(types);
  const auto nv = split(names);
  std::string unknown;
  for (std::size_t i = 0; i < tv.size() && i < nv.size(); ++i)
    if (tv[i] == "NOT_FOUND") unknown += (unknown.empty() ? "" : ", ") + std::string(nv[i]);
  if (!unknown.empty()) {
    *err = "controller refused the output recipe: unknown field(s) " + unknown +
           " (NOT_FOUND; check the names against the RTDE guide for this controller version)";
    return false;
  }
  if (tv.size() != nv.size() || recipe_id_ == 0) {
    *err = "controller refused the output recipe \"" + names + "\" (reply: id " +
           std::to_string(recipe_id_) + ", types \"" + types + "\")";
    return false;
  }
  std::size_t off = 0;
  bool have_t = false, have_tcp = false;
  for (std::size_t i = 0; i < tv.size(); ++i) {
    const std::size_t sz = rtde::type_size(tv[i]);
    if (sz == 0) {
      *err = "output " + std::string(nv[i]) + " has unsupported type " + std::string(tv[i]);
      return false;
    }
    if (nv[i] == "timestamp") {
      have_t = tv[i] == "DOUBLE";
      off_timestamp_ = off;
    } else if (nv[i] == "actual_TCP_pose") {
      have_tcp = tv[i] == "VECTOR6D";
      off_tcp_ = off;
    }
    off += sz;
  }
  if (!have_t || !have_tcp) {
    *err = "controller reports unexpected types \"" + types + "\" for \"" + names + "\"";
    return false;
  }
  data_size_ = 1 + off;

  if (!send_all(b, rtde::encode_empty(b, sizeof b, rtde::kStart)) ||
      !wait_reply(rtde::kStart, &p, deadline, err))
    return err->empty() ? (*err = "send failed", false) : false;
  if (!rtde::decode_u8(p, &ok) || !ok) {
    *err = "controller refused to start the stream";
    return false;
  }
  return true;
}

void RtdePoseSource::drop_connection(const char* why) noexcept {
  if (fd_ >= 0) ::close(fd_);
  fd_ = -1;
  reader_.clear();
  counters_.drops.fetch_add(1, std::memory_order_relaxed);
  set_error("%s", why);
  backoff_s_ =
      backoff_s_ == 0 ? opt_.reconnect_min_s : std::min(2 * backoff_s_, opt_.reconnect_max_s);
  next_attempt_ns_ = monotonic_ns() + ns_from_seconds(backoff_s_);
}

bool RtdePoseSource::try_reconnect() noexcept {
  if (monotonic_ns() < next_attempt_ns_) return false;
  bool ok = false;
  try {
    std::string err;
    ok = open_and_handshake(&err);
    if (!ok) set_error("reconnect: %s", err.c_str());
  } catch (...) {
    ok = false;
  }
  if (ok) {
    counters_.connects.fetch_add(1, std::memory_order_relaxed);
    return true;
  }
  counters_.connect_failures.fetch_add(1, std::memory_order_relaxed);
  backoff_s_ =
      backoff_s_ == 0 ? opt_.reconnect_min_s : std::min(2 * backoff_s_, opt_.reconnect_max_s);
  next_attempt_ns_ = monotonic_ns() + ns_from_seconds(backoff_s_);
  return false;
}

bool RtdePoseSource::receive(int timeout_ms, bool* lost) noexcept {
  *lost = false;
  if (fd_ < 0) {
    *lost = true;
    return false;
  }
  if (timeout_ms > 0) {
    pollfd pf{fd_, POLLIN, 0};
    if (::poll(&pf, 1, timeout_ms) <= 0) return false;
  }
  std::uint8_t* dst = reader_.write_ptr();
  const std::size_t space = reader_.write_space();
  if (space == 0) return false;
  iovec iov{dst, space};
  alignas(cmsghdr) char ctrl[CMSG_SPACE(sizeof(timespec)) * 2];
  msghdr msg{};
  msg.msg_iov = &iov;
  msg.msg_iovlen = 1;
  msg.msg_control = ctrl;
  msg.msg_controllen = sizeof ctrl;
  const ssize_t n = ::recvmsg(fd_, &msg, MSG_DONTWAIT);
  if (n > 0) {
    reader_.commit(static_cast<std::size_t>(n));
    const TimeNs mono = monotonic_ns();
    TimeNs recv = mono;
    for (cmsghdr* c = CMSG_FIRSTHDR(&msg); c; c = CMSG_NXTHDR(&msg, c)) {
      if (c->cmsg_level == SOL_SOCKET && c->cmsg_type == SCM_TIMESTAMPNS) {
        timespec ts;
        std::memcpy(&ts, CMSG_DATA(c), sizeof ts);
        // The stamp is CLOCK_REALTIME: carry it over as its age, which a wall-clock step
        // between the two reads cannot make absurd once clamped.
        const TimeNs age =
            realtime_ns() - (static_cast<TimeNs>(ts.tv_sec) * kNsPerSecond + ts.tv_nsec);
        if (age >= 0 && age < kNsPerSecond) recv = mono - age;
      }
    }
    last_recv_ns_ = recv;
    last_data_ns_ = mono;
    return true;
  }
  if (n == 0) {
    *lost = true;
    drop_connection("controller closed the connection");
    return false;
  }
  if (errno == EAGAIN || errno == EWOULDBLOCK || errno == EINTR) return false;
  *lost = true;
  char m[96];
  std::snprintf(m, sizeof m, "read error: %s", std::strerror(errno));
  drop_connection(m);
  return false;
}

RtdePoseSource::Poll RtdePoseSource::poll_packet(rtde::PacketView* out, int timeout_ms) noexcept {
  for (;;) {
    const rtde::RtdeParseError e = reader_.next(out);
    if (e == rtde::RtdeParseError::kNone) {
      ++packet_no_;
      counters_.packets.fetch_add(1, std::memory_order_relaxed);
      return Poll::kPacket;
    }
    if (e == rtde::RtdeParseError::kGarbage || e == rtde::RtdeParseError::kOversized) {
      ++packet_no_;
      (e == rtde::RtdeParseError::kGarbage ? counters_.malformed : counters_.oversized)
          .fetch_add(1, std::memory_order_relaxed);
      return Poll::kRejected;
    }
    bool lost = false;
    if (!receive(timeout_ms, &lost)) return lost ? Poll::kLost : Poll::kNothing;
    timeout_ms = 0;  // data came: drain what is there, do not wait again
  }
}

PoseSource::ReadResult RtdePoseSource::handle_data(const rtde::PacketView& p, TimeNs recv_ns,
                                                   PoseSample* out, PoseReject* why,
                                                   std::uint64_t* where) noexcept {
  *where = packet_no_;
  if (p.payload_size != data_size_ || p.payload[0] != recipe_id_) {
    counters_.malformed.fetch_add(1, std::memory_order_relaxed);
    *why = PoseReject::kMalformed;
    return ReadResult::kRejected;
  }
  const std::uint8_t* d = p.payload + 1;
  const double ts = rtde::get_f64(d + off_timestamp_);
  if (!std::isfinite(ts) || ts < 0 || ts > 1e9) {  // seconds since controller start
    counters_.malformed.fetch_add(1, std::memory_order_relaxed);
    *why = PoseReject::kMalformed;
    return ReadResult::kRejected;
  }
  const TimeNs ctrl = static_cast<TimeNs>(std::llround(ts * 1e9));
  if (last_controller_ns_ >= 0 && ctrl > last_controller_ns_ && frequency_ > 0) {
    const double periods = static_cast<double>(ctrl - last_controller_ns_) * frequency_ * 1e-9;
    if (periods > 1.5)
      counters_.skipped.fetch_add(static_cast<std::uint64_t>(std::llround(periods)) - 1,
                                  std::memory_order_relaxed);
  }
  last_controller_ns_ = ctrl;
  const std::uint64_t resets = clock_.resets();
  clock_.feed(ctrl, recv_ns);
  if (clock_.resets() != resets) counters_.clock_resets.fetch_add(1, std::memory_order_relaxed);
  TimeNs t = recv_ns;
  clock_.to_host(ctrl, &t);
  if (recv_ns - t > ns_from_seconds(opt_.late_s))
    counters_.late.fetch_add(1, std::memory_order_relaxed);
  backoff_s_ = 0;  // the link delivers: the next loss starts the back-off afresh

  double rv[3];
  for (int i = 0; i < 3; ++i) {
    out->position_m[i] = rtde::get_f64(d + off_tcp_ + 8 * i);
    rv[i] = rtde::get_f64(d + off_tcp_ + 24 + 8 * i);
  }
  rotation_vector_to_quaternion(rv, out->orientation_xyzw);
  out->t_sample_ns = t;
  out->t_published_ns = recv_ns;
  out->seq = seq_++;
  counters_.poses.fetch_add(1, std::memory_order_relaxed);
  *why = PoseReject::kNone;
  return ReadResult::kPose;
}

PoseSource::ReadResult RtdePoseSource::read_live(PoseSample* out, PoseReject* why,
                                                 std::uint64_t* where) noexcept {
  PoseReject w0 = PoseReject::kNone;
  std::uint64_t where0 = 0;
  if (!why) why = &w0;
  if (!where) where = &where0;
  if (fd_ < 0 && !try_reconnect()) return ReadResult::kRetry;
  for (int guard = 0; guard < 64; ++guard) {
    rtde::PacketView p;
    switch (poll_packet(&p, 1)) {
      case Poll::kPacket:
        if (p.type == rtde::kDataPackage) return handle_data(p, last_recv_ns_, out, why, where);
        if (p.type == rtde::kTextMessage) {
          rtde::TextMessage m;
          counters_.text_messages.fetch_add(1, std::memory_order_relaxed);
          if (rtde::decode_text_message(p, &m) && m.level <= rtde::kError)
            set_error("controller says (%.*s): %.*s", static_cast<int>(m.source.size()),
                      m.source.data(), static_cast<int>(m.message.size()), m.message.data());
        }
        continue;  // other packets (a late reply) carry no pose
      case Poll::kRejected:
        *why = PoseReject::kMalformed;
        *where = packet_no_;
        return ReadResult::kRejected;
      case Poll::kNothing:
        if (monotonic_ns() - last_data_ns_ > ns_from_seconds(opt_.stall_timeout_s))
          drop_connection("no data from the controller within stall_timeout_s");
        return ReadResult::kRetry;
      case Poll::kLost:
        return ReadResult::kRetry;
    }
  }
  return ReadResult::kRetry;
}

PoseSource::ReadResult RtdePoseSource::read(PoseSample* out, PoseReject* why,
                                            std::uint64_t* where) noexcept {
  if (backlog_pos_ < backlog_n_) {
    const Held& h = backlog_[backlog_pos_++];
    *out = h.pose;
    if (why) *why = h.why;
    if (where) *where = h.where;
    return h.result;
  }
  return read_live(out, why, where);
}

bool RtdePoseSource::wait_for_clock(int min_samples, double timeout_s) {
  const TimeNs deadline = monotonic_ns() + ns_from_seconds(timeout_s);
  while (clock_.samples() < static_cast<std::uint64_t>(min_samples) && monotonic_ns() < deadline &&
         backlog_n_ < kBacklog) {
    Held& h = backlog_[backlog_n_];
    h.why = PoseReject::kNone;
    h.where = 0;
    h.result = read_live(&h.pose, &h.why, &h.where);
    h.controller_ns = last_controller_ns_;
    if (h.result == ReadResult::kPose || h.result == ReadResult::kRejected) ++backlog_n_;
  }
  // Re-stamp the held poses with the settled estimate: the first ones were mapped with only a
  // few samples, and must agree with what controller_to_host_ns() now tells the frames.
  for (int i = 0; i < backlog_n_; ++i)
    if (backlog_[i].result == ReadResult::kPose)
      clock_.to_host(backlog_[i].controller_ns, &backlog_[i].pose.t_sample_ns);
  return clock_.samples() >= static_cast<std::uint64_t>(min_samples);
}

bool RtdePoseSource::controller_to_host_ns(double controller_s, TimeNs* host_ns) const noexcept {
  return clock_.to_host(static_cast<TimeNs>(std::llround(controller_s * 1e9)), host_ns);
}

std::vector<std::pair<std::string, std::uint64_t>> RtdePoseSource::source_counters() const {
  const Counters& c = counters_;
  return {{"packets", c.packets.load()},
          {"poses", c.poses.load()},
          {"malformed", c.malformed.load()},
          {"oversized", c.oversized.load()},
          {"skipped_packages", c.skipped.load()},
          {"late", c.late.load()},
          {"connection_drops", c.drops.load()},
          {"connects", c.connects.load()},
          {"connect_failures", c.connect_failures.load()},
          {"text_messages", c.text_messages.load()},
          {"clock_resets", c.clock_resets.load()}};
}

}  // namespace echosight
