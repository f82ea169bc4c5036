// The interface bit-rate check (host/can_link_info.h): the rtnetlink answer parser on crafted
// RTM_NEWLINK messages (this kernel has no CAN interface to ask), the check's verdicts, and the
// real query on the loopback interface (not CAN: refused by the check).
#include "firmware_bridge/host/can_link_info.h"

#include <gtest/gtest.h>
#include <linux/can/netlink.h>
#include <linux/if_link.h>
#include <linux/netlink.h>
#include <linux/rtnetlink.h>

#include <cerrno>
#include <cstring>
#include <vector>

using namespace echosight::can;

namespace {

// Builds a netlink message: header, ifinfomsg, then (nested) attributes.
class Msg {
 public:
  explicit Msg(std::uint16_t type) {
    nlmsghdr h{};
    h.nlmsg_type = type;
    put(&h, sizeof h);
    if (type == RTM_NEWLINK) {
      ifinfomsg i{};
      i.ifi_index = 7;
      put(&i, sizeof i);
    }
  }
  void error(int err) {
    nlmsgerr e{};
    e.error = -err;
    put(&e, sizeof e);
  }
  std::size_t open(std::uint16_t type) {
    const std::size_t at = b_.size();
    rtattr a{};
    a.rta_type = type;
    put(&a, sizeof a);
    return at;
  }
  void close(std::size_t at) {
    const auto len = static_cast<std::uint16_t>(b_.size() - at);
    std::memcpy(b_.data() + at, &len, sizeof len);  // rta_len
    pad();
  }
  void attr(std::uint16_t type, const void* p, std::size_t n) {
    const std::size_t at = open(type);
    put(p, n);
    const auto len = static_cast<std::uint16_t>(b_.size() - at);
    std::memcpy(b_.data() + at, &len, sizeof len);
    pad();
  }
  std::vector<std::uint8_t>& bytes() {
    const auto len = static_cast<std::uint32_t>(b_.size());
    std::memcpy(b_.data(), &len, sizeof len);  // nlmsg_len
    return b_;
  }

 private:
  void put(const void* p, std::size_t n) {
    const std::size_t at = b_.size();
    b_.resize(at + n);  // (resize + memcpy: GCC 12 misreads insert() of a range here)
    std::memcpy(b_.data() + at, p, n);
  }
  void pad() {
    while (b_.size() % 4) b_.push_back(0);
  }
  std::vector<std::uint8_t> b_;
};

std::vector<std::uint8_t> can_link(const char* kind, std::uint32_t bitrate,
                                   std::uint32_t dbitrate) {
  Msg m(RTM_NEWLINK);
  m.attr(IFLA_IFNAME, "can0", 5);
  const std::size_t li = m.open(IFLA_LINKINFO);
  m.attr(IFLA_INFO_KIND, kind, std::strlen(kind) + 1);
  if (bitrate != 0) {
    const std::size_t data = m.open(IFLA_INFO_DATA);
    can_bittiming bt{};
    bt.bitrate = bitrate;
    bt.sample_point = 875;
    m.attr(IFLA_CAN_BITTIMING, &bt, sizeof bt);
    if (dbitrate != 0) {
      bt.bitrate = dbitrate;
      m.attr(IFLA_CAN_DATA_BITTIMING, &bt, sizeof bt);
    }
    const std::uint32_t state = CAN_STATE_ERROR_ACTIVE;
    m.attr(IFLA_CAN_STATE, &state, sizeof state);
    m.close(data);
  }
  m.close(li);
  return m.bytes();
}

}  // namespace

TEST(CanLinkInfo, ParsesBitRatesFromACanLinkMessage) {
  const auto msg = can_link("can", 500'000, 2'000'000);
  CanLinkInfo info;
  std::string error;
  ASSERT_TRUE(parse_can_link(msg.data(), msg.size(), &info, &error)) << error;
  EXPECT_EQ(info.kind, "can");
  EXPECT_EQ(info.bitrate, 500'000u);
  EXPECT_EQ(info.data_bitrate, 2'000'000u);
  EXPECT_EQ(check_can_bitrates(info, 0, 0), "");
  EXPECT_EQ(check_can_bitrates(info, 500'000, 2'000'000), "");
  const std::string wrong = check_can_bitrates(info, 1'000'000, 0);
  EXPECT_NE(wrong.find("500000"), std::string::npos) << wrong;
  EXPECT_NE(wrong.find("poses.can_bitrate expects 1000000"), std::string::npos) << wrong;
  const std::string wrong_fd = check_can_bitrates(info, 500'000, 5'000'000);
  EXPECT_NE(wrong_fd.find("poses.can_data_bitrate expects 5000000"), std::string::npos) << wrong_fd;
}

TEST(CanLinkInfo, ClassicControllerHasNoDataBitRate) {
  const auto msg = can_link("can", 1'000'000, 0);
  CanLinkInfo info;
  std::string error;
  ASSERT_TRUE(parse_can_link(msg.data(), msg.size(), &info, &error)) << error;
  EXPECT_EQ(info.bitrate, 1'000'000u);
  EXPECT_EQ(info.data_bitrate, 0u);
  EXPECT_NE(check_can_bitrates(info, 1'000'000, 2'000'000), "");  // FD expected, not set up
}

TEST(CanLinkInfo, VirtualInterfacePassesAnyExpectation) {
  const auto msg = can_link("vcan", 0, 0);
  CanLinkInfo info;
  std::string error;
  ASSERT_TRUE(parse_can_link(msg.data(), msg.size(), &info, &error)) << error;
  EXPECT_EQ(info.kind, "vcan");
  EXPECT_EQ(check_can_bitrates(info, 1'000'000, 5'000'000), "");
}

TEST(CanLinkInfo, ErrorsAndMalformedAnswersAreNamed) {
  CanLinkInfo info;
  std::string error;
  Msg e(NLMSG_ERROR);
  e.error(ENODEV);
  auto& eb = e.bytes();
  EXPECT_FALSE(parse_can_link(eb.data(), eb.size(), &info, &error));
  EXPECT_NE(error.find(std::strerror(ENODEV)), std::string::npos) << error;

  auto msg = can_link("can", 500'000, 0);
  EXPECT_FALSE(parse_can_link(msg.data(), 8, &info, &error));  // cut inside the header
  EXPECT_NE(error.find("short"), std::string::npos) << error;
  // An attribute claiming to run past the message.
  auto bad = msg;
  const std::size_t first_attr = NLMSG_LENGTH(sizeof(ifinfomsg));
  const std::uint16_t huge = 0x7000;
  std::memcpy(bad.data() + first_attr, &huge, sizeof huge);
  EXPECT_FALSE(parse_can_link(bad.data(), bad.size(), &info, &error));
  EXPECT_NE(error.find("malformed"), std::string::npos) << error;
}

TEST(CanLinkInfo, QueriesTheKernelAndRefusesANonCanInterface) {
  CanLinkInfo info;
  std::string error;
  ASSERT_TRUE(query_can_link("lo", &info, &error)) << error;
  EXPECT_EQ(info.bitrate, 0u);
  const std::string why = check_can_bitrates(info, 500'000, 0);
  EXPECT_NE(why.find("not a CAN interface"), std::string::npos) << why;
  EXPECT_FALSE(query_can_link("nosuchcan9", &info, &error));
  EXPECT_NE(error.find("no such interface"), std::string::npos) << error;
}
