// The SocketCAN driver over an AF_UNIX SOCK_SEQPACKET socketpair (the kernel frame layout,
// 16 / 72 bytes a packet): classic and FD frames both ways, recvmmsg batches, kernel receive
// stamps, bad packet sizes counted, the peer closing; and a real CAN socket where AF_CAN exists.
#include <gtest/gtest.h>
#include <linux/can.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>

#include "firmware_bridge/host/socketcan.h"

using namespace echosight;
using namespace echosight::can;

TEST(CanSocket, ClassicAndFdOverASocketpairInBatchesWithStamps) {
  int sv[2];
  ASSERT_EQ(::socketpair(AF_UNIX, SOCK_SEQPACKET, 0, sv), 0);
  SocketCan tx(sv[0], true), rx(sv[1], true);
  const TimeNs before = monotonic_ns();
  for (int i = 0; i < 100; ++i) {
    CanFrame f;
    f.id = 0x110 + (i % 4);
    f.len = 8;
    if (i % 10 == 0) {
      f.flags = CanFrame::kFd | CanFrame::kBrs;
      f.len = 48;
    }
    if (i == 7) {
      f.flags = CanFrame::kError;
      f.id = err::kController;
      f.data[1] = err::kCtrlRxPassive;
    }
    if (i == 8) {
      f.flags = CanFrame::kExtended;
      f.id = 0x1ABCDEF;
    }
    for (int b = 0; b < f.len; ++b) f.data[b] = static_cast<std::uint8_t>(i + b);
    if (i == 7) f.data[1] = err::kCtrlRxPassive;
    ASSERT_TRUE(tx.send(f));
  }
  RxFrame got[SocketCan::kMaxBatch];
  int total = 0;
  while (total < 100) {
    const int n = rx.receive(got, SocketCan::kMaxBatch, 100);
    ASSERT_GT(n, 0);
    for (int k = 0; k < n; ++k) {
      const int i = total + k;
      const CanFrame& f = got[k].frame;
      EXPECT_GE(got[k].rx_ns, before - 1'000'000);
      EXPECT_LE(got[k].rx_ns, monotonic_ns());
      if (i == 7) {
        EXPECT_TRUE(f.is_error());
        EXPECT_EQ(f.id, err::kController);
        EXPECT_EQ(f.data[1], err::kCtrlRxPassive);
        continue;
      }
      if (i == 8) {
        EXPECT_TRUE(f.flags & CanFrame::kExtended);
        EXPECT_EQ(f.id, 0x1ABCDEFu);
        continue;
      }
      EXPECT_EQ(f.is_fd(), i % 10 == 0) << i;
      EXPECT_EQ(f.len, i % 10 == 0 ? 48 : 8);
      EXPECT_EQ(f.data[f.len - 1], static_cast<std::uint8_t>(i + f.len - 1));
    }
    total += n;
  }
  EXPECT_EQ(total, 100);
  EXPECT_LT(rx.batches(), 10u) << "recvmmsg should take many frames a call";
  // A packet of the wrong size is counted, not passed up.
  const std::uint8_t junk[5] = {1, 2, 3, 4, 5};
  ASSERT_EQ(::send(sv[0], junk, 5, 0), 5);
  EXPECT_EQ(rx.receive(got, 8, 100), 0);
  EXPECT_EQ(rx.bad_packets(), 1u);
  // The peer goes away: end of stream.
  ::shutdown(sv[0], SHUT_RDWR);
  EXPECT_EQ(rx.receive(got, 8, 100), -1);
  EXPECT_TRUE(rx.closed());
}

TEST(CanSocket, WireLayoutIsTheKernels) {
  CanFrame f;
  f.id = 0x120;
  f.flags = CanFrame::kFd | CanFrame::kBrs;
  f.len = 12;
  f.data[11] = 0xAB;
  std::uint8_t w[CANFD_MTU];
  ASSERT_EQ(SocketCan::to_wire(f, w), CANFD_MTU);
  canfd_frame k;
  std::memcpy(&k, w, sizeof k);
  EXPECT_EQ(k.can_id, 0x120u);
  EXPECT_EQ(k.len, 12);
  EXPECT_EQ(k.flags & CANFD_BRS, CANFD_BRS);
  EXPECT_EQ(k.data[11], 0xAB);
  k.len = 13;  // not a CAN FD length
  std::memcpy(w, &k, sizeof k);
  CanFrame back;
  EXPECT_FALSE(SocketCan::from_wire(w, CANFD_MTU, &back));
  can_frame c{};
  c.can_id = 0x101 | CAN_RTR_FLAG;
  c.len = 9;  // more than 8
  EXPECT_FALSE(SocketCan::from_wire(reinterpret_cast<std::uint8_t*>(&c), CAN_MTU, &back));
}

// On a vcan interface (`ip link add vcan0 type vcan && ip link set vcan0 up`): the bridge's
// side sends a pose frame, a frame with an identifier not in the DBC and a host command; the
// host's socket gets only the pose frame (kernel filter), with a kernel receive stamp, and the
// bridge's socket only the host command.
TEST(CanSocket, RealCanInterfaceWithFiltersAndStamps) {
  std::string error;
  const int fd = SocketCan::open_interface("vcan0", &error);
  if (fd < 0) GTEST_SKIP() << "no real CAN socket here: " << error;
  const int bfd = SocketCan::open_interface("vcan0", &error, true);
  ASSERT_GE(bfd, 0) << error;
  SocketCan host(fd, true), bridge(bfd, true);
  RxFrame got[8];
  while (host.receive(got, 8, 0) > 0) {
  }
  CanFrame pose, unknown, command;
  pose.id = 0x110;  // PoseTime
  pose.len = 8;
  pose.data[0] = 0xA5;
  unknown.id = 0x555;
  unknown.len = 8;
  command.id = 0x180;  // HostCommand
  command.len = 8;
  const TimeNs before = monotonic_ns();
  ASSERT_TRUE(bridge.send(unknown));
  ASSERT_TRUE(bridge.send(pose));
  ASSERT_TRUE(host.send(command));
  int n = host.receive(got, 8, 200);
  ASSERT_EQ(n, 1) << "the kernel filter let through a frame not for the host";
  EXPECT_EQ(got[0].frame.id, 0x110u);
  EXPECT_EQ(got[0].frame.data[0], 0xA5);
  EXPECT_GE(got[0].rx_ns, before - 1'000'000);  // the stamp is mapped from CLOCK_REALTIME
  EXPECT_LE(got[0].rx_ns, monotonic_ns() + 1'000'000);
  n = bridge.receive(got, 8, 200);
  ASSERT_EQ(n, 1);
  EXPECT_EQ(got[0].frame.id, 0x180u);
  EXPECT_EQ(host.kernel_drops(), 0u);
}
