#include "firmware_bridge/host/socketcan.h"

#include <linux/can.h>
#include <linux/can/error.h>
#include <linux/can/raw.h>
#include <net/if.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>

#include "firmware_bridge/core/protocol.h"

namespace echosight::can {

namespace {

TimeNs realtime_ns() noexcept {
  timespec ts{};
  clock_gettime(CLOCK_REALTIME, &ts);
  return static_cast<TimeNs>(ts.tv_sec) * kNsPerSecond + ts.tv_nsec;
}

static_assert(sizeof(can_frame) == 16 && sizeof(canfd_frame) == 72);

}  // namespace

int SocketCan::open_interface(const std::string& ifname, std::string* error, bool as_bridge) {
  const int fd = ::socket(PF_CAN, SOCK_RAW | SOCK_CLOEXEC, CAN_RAW);
  if (fd < 0) {
    *error = std::string("socket(PF_CAN): ") + std::strerror(errno);
    return -1;
  }
  auto fail = [&](const char* what) {
    *error = ifname + ": " + what + ": " + std::strerror(errno);
    ::close(fd);
    return -1;
  };
  const int one = 1;
  if (::setsockopt(fd, SOL_CAN_RAW, CAN_RAW_FD_FRAMES, &one, sizeof one) != 0)
    return fail("CAN_RAW_FD_FRAMES (interface without CAN FD support?)");
  // Kernel filters: only the bridge's messages reach us.
  can_filter filters[16];
  int nf = 0;
  for (int i = 0; i < message_count() && nf < 16; ++i) {
    const MessageDef& m = message_at(i);
    if ((m.sender[0] == 'B') == as_bridge) continue;
    filters[nf].can_id = m.id;
    filters[nf].can_mask = CAN_SFF_MASK | CAN_EFF_FLAG | CAN_RTR_FLAG;
    ++nf;
  }
  if (::setsockopt(fd, SOL_CAN_RAW, CAN_RAW_FILTER, filters,
                   static_cast<socklen_t>(sizeof(can_filter) * static_cast<std::size_t>(nf))) != 0)
    return fail("CAN_RAW_FILTER");
  const can_err_mask_t err_mask = CAN_ERR_TX_TIMEOUT | CAN_ERR_CRTL | CAN_ERR_PROT | CAN_ERR_TRX |
                                  CAN_ERR_ACK | CAN_ERR_BUSOFF | CAN_ERR_BUSERROR |
                                  CAN_ERR_RESTARTED;
  if (::setsockopt(fd, SOL_CAN_RAW, CAN_RAW_ERR_FILTER, &err_mask, sizeof err_mask) != 0)
    return fail("CAN_RAW_ERR_FILTER");
  const unsigned idx = ::if_nametoindex(ifname.c_str());
  if (idx == 0) return fail("no such interface");
  sockaddr_can addr{};
  addr.can_family = AF_CAN;
  addr.can_ifindex = static_cast<int>(idx);
  if (::bind(fd, reinterpret_cast<sockaddr*>(&addr), sizeof addr) != 0) return fail("bind");
  return fd;
}

SocketCan::SocketCan(int fd, bool own) : fd_(fd), own_(own) {
  const int one = 1;
  // Either may be refused by a socket type that has no such notion; the stamps then fall
  // back to the time of the read, and drops stay 0.
  (void)::setsockopt(fd_, SOL_SOCKET, SO_TIMESTAMPNS, &one, sizeof one);
  (void)::setsockopt(fd_, SOL_SOCKET, SO_RXQ_OVFL, &one, sizeof one);
}

SocketCan::~SocketCan() {
  if (own_ && fd_ >= 0) ::close(fd_);
}

bool SocketCan::from_wire(const std::uint8_t* p, int n, CanFrame* f) noexcept {
  if (n != CAN_MTU && n != CANFD_MTU) return false;
  canfd_frame w{};
  std::memcpy(&w, p, static_cast<std::size_t>(n));
  *f = CanFrame{};
  const canid_t id = w.can_id;
  if (n == CANFD_MTU) {
    if (w.len > CANFD_MAX_DLEN || !valid_fd_length(w.len)) return false;
    f->flags |= CanFrame::kFd;
    if (w.flags & CANFD_BRS) f->flags |= CanFrame::kBrs;
    if (w.flags & CANFD_ESI) f->flags |= CanFrame::kEsi;
  } else if (w.len > CAN_MAX_DLEN) {
    return false;
  }
  if (id & CAN_ERR_FLAG) {
    f->flags |= CanFrame::kError;
    f->id = id & CAN_ERR_MASK;
  } else if (id & CAN_EFF_FLAG) {
    f->flags |= CanFrame::kExtended;
    f->id = id & CAN_EFF_MASK;
  } else {
    f->id = id & CAN_SFF_MASK;
  }
  if (id & CAN_RTR_FLAG) f->flags |= CanFrame::kRtr;
  f->len = w.len;
  std::memcpy(f->data, w.data, w.len);
  return true;
}

int SocketCan::to_wire(const CanFrame& f, std::uint8_t* p) noexcept {
  canfd_frame w{};
  w.can_id = f.id;
  if (f.is_error())
    w.can_id = (f.id & CAN_ERR_MASK) | CAN_ERR_FLAG;
  else if (f.flags & CanFrame::kExtended)
    w.can_id = (f.id & CAN_EFF_MASK) | CAN_EFF_FLAG;
  else
    w.can_id = f.id & CAN_SFF_MASK;
  if (f.flags & CanFrame::kRtr) w.can_id |= CAN_RTR_FLAG;
  const int max = f.is_fd() ? CANFD_MAX_DLEN : CAN_MAX_DLEN;
  w.len = static_cast<std::uint8_t>(f.len > max ? max : f.len);
  std::memcpy(w.data, f.data, w.len);
  if (f.is_fd()) {
    w.flags = static_cast<std::uint8_t>(((f.flags & CanFrame::kBrs) ? CANFD_BRS : 0) |
                                        ((f.flags & CanFrame::kEsi) ? CANFD_ESI : 0) | CANFD_FDF);
    std::memcpy(p, &w, CANFD_MTU);
    return CANFD_MTU;
  }
  std::memcpy(p, &w, CAN_MTU);
  return CAN_MTU;
}

int SocketCan::receive(RxFrame* out, int cap, int timeout_ms) noexcept {
  if (fd_ < 0 || closed_) return -1;
  if (cap > kMaxBatch) cap = kMaxBatch;
  if (timeout_ms > 0) {
    pollfd pf{fd_, POLLIN, 0};
    const int pr = ::poll(&pf, 1, timeout_ms);
    if (pr <= 0) return 0;
  }
  alignas(8) std::uint8_t bufs[kMaxBatch][CANFD_MTU + 8];
  alignas(cmsghdr) char ctrl[kMaxBatch]
                            [CMSG_SPACE(sizeof(timespec)) + CMSG_SPACE(sizeof(std::uint32_t))];
  iovec iov[kMaxBatch];
  mmsghdr msgs[kMaxBatch];
  for (int i = 0; i < cap; ++i) {
    iov[i] = iovec{bufs[i], sizeof bufs[i]};
    msgs[i] = mmsghdr{};
    msgs[i].msg_hdr.msg_iov = &iov[i];
    msgs[i].msg_hdr.msg_iovlen = 1;
    msgs[i].msg_hdr.msg_control = ctrl[i];
    msgs[i].msg_hdr.msg_controllen = sizeof ctrl[i];
  }
  const int n = ::recvmmsg(fd_, msgs, static_cast<unsigned>(cap), MSG_DONTWAIT, nullptr);
  if (n < 0) {
    if (errno == EAGAIN || errno == EWOULDBLOCK || errno == EINTR) return 0;
    closed_ = true;
    return -1;
  }
  if (n == 0) return 0;
  ++batches_;
  const TimeNs mono = monotonic_ns(), real = realtime_ns();
  int got = 0;
  for (int i = 0; i < n; ++i) {
    const int len = static_cast<int>(msgs[i].msg_len);
    if (len == 0) {  // a zero-length packet: the peer closed (SOCK_SEQPACKET end of file)
      closed_ = true;
      break;
    }
    TimeNs rx = mono;
    msghdr& h = msgs[i].msg_hdr;
    for (cmsghdr* c = CMSG_FIRSTHDR(&h); c; c = CMSG_NXTHDR(&h, c)) {
      if (c->cmsg_level != SOL_SOCKET) continue;
      if (c->cmsg_type == SCM_TIMESTAMPNS) {
        timespec ts;
        std::memcpy(&ts, CMSG_DATA(c), sizeof ts);
        // CLOCK_REALTIME stamp: carried over as its age (a wall-clock step cannot make it absurd).
        const TimeNs age = real - (static_cast<TimeNs>(ts.tv_sec) * kNsPerSecond + ts.tv_nsec);
        if (age >= 0 && age < kNsPerSecond) rx = mono - age;
      } else if (c->cmsg_type == SO_RXQ_OVFL) {
        std::uint32_t ovfl;
        std::memcpy(&ovfl, CMSG_DATA(c), sizeof ovfl);
        kernel_drops_ += static_cast<std::uint32_t>(ovfl - last_ovfl_);
        last_ovfl_ = ovfl;
      }
    }
    if (!from_wire(bufs[i], len, &out[got].frame)) {
      ++bad_packets_;
      continue;
    }
    out[got].rx_ns = rx;
    ++got;
  }
  if (got == 0 && closed_) return -1;
  return got;
}

bool SocketCan::send(const CanFrame& f) noexcept {
  if (fd_ < 0) return false;
  std::uint8_t buf[CANFD_MTU];
  const int n = to_wire(f, buf);
  while (true) {
    const ssize_t w = ::send(fd_, buf, static_cast<std::size_t>(n), MSG_NOSIGNAL);
    if (w == n) return true;
    if (w < 0 && errno == EINTR) continue;
    if (w < 0 && (errno == EAGAIN || errno == ENOBUFS)) {
      pollfd pf{fd_, POLLOUT, 0};
      ::poll(&pf, 1, 10);
      continue;
    }
    return false;
  }
}

}  // namespace echosight::can
