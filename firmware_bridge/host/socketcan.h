#pragma once
// SocketCan: the host driver for the bridge's bus. A raw CAN socket (PF_CAN, SOCK_RAW, CAN_RAW)
// with CAN FD frames enabled, kernel receive filters for the DBC's bridge identifiers, all
// error classes subscribed (bus-off, error passive / warning, controller restarted, ...),
// kernel receive stamps (SO_TIMESTAMPNS), SO_RXQ_OVFL drop counts and recvmmsg batching.
//
// The driver also takes any already open packet socket that carries the kernel's frame
// layout, one frame per packet (struct can_frame, 16 bytes, or struct canfd_frame, 72 bytes):
// tests and the bridge simulator use one end of an AF_UNIX SOCK_SEQPACKET socketpair.
//
// Error recovery (docs/can-protocol.md, "Bus errors"): the driver passes error frames up; the
// pose source counts them and, on bus-off, drops a half-received pose and waits; the
// controller's automatic restart (`ip link set can0 type can restart-ms 100`) brings the bus
// back and "controller restarted" is counted. The socket stays open throughout.
//
// Contract: open_interface() / the constructor run on the main thread; receive() / send() are
// noexcept, allocation-free, called from one thread.
#include <cstdint>
#include <string>

#include "firmware_bridge/core/can_frame.h"
#include "pipeline/runtime/clock.h"

namespace echosight::can {

struct RxFrame {
  CanFrame frame;
  TimeNs rx_ns = 0;  // kernel receive stamp, on CLOCK_MONOTONIC
};

class SocketCan {
 public:
  static constexpr int kMaxBatch = 64;
  // Opens and binds a raw CAN socket on ifname with our filters. -1 with *error on failure
  // (for example "socket(PF_CAN): Address family not supported by protocol").
  // as_bridge: filter for what the host sends instead (the bridge simulator's side).
  static int open_interface(const std::string& ifname, std::string* error, bool as_bridge = false);

  // Takes an open socket (own: closes it at destruction). Sets SO_TIMESTAMPNS and SO_RXQ_OVFL
  // where the socket supports them.
  SocketCan(int fd, bool own);
  ~SocketCan();
  SocketCan(const SocketCan&) = delete;
  SocketCan& operator=(const SocketCan&) = delete;

  // Up to cap frames (recvmmsg), waiting up to timeout_ms (0: none). Returns the count, 0 when
  // nothing came, -1 when the peer closed or the socket failed (then closed() is true).
  int receive(RxFrame* out, int cap, int timeout_ms) noexcept;
  bool send(const CanFrame& f) noexcept;

  int fd() const { return fd_; }
  bool closed() const { return closed_; }
  std::uint64_t kernel_drops() const { return kernel_drops_; }  // SO_RXQ_OVFL
  std::uint64_t bad_packets() const { return bad_packets_; }    // not 16 or 72 bytes
  std::uint64_t batches() const { return batches_; }

  // Wire layout <-> CanFrame (kernel struct can_frame / canfd_frame). from_wire: false when
  // the size or the length field is invalid.
  static bool from_wire(const std::uint8_t* p, int n, CanFrame* f) noexcept;
  static int to_wire(const CanFrame& f, std::uint8_t* p) noexcept;  // returns 16 or 72

 private:
  int fd_ = -1;
  bool own_ = false, closed_ = false;
  std::uint64_t kernel_drops_ = 0, bad_packets_ = 0, batches_ = 0;
  std::uint32_t last_ovfl_ = 0;
};

}  // namespace echosight::can
