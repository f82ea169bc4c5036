#include "firmware_bridge/host/can_link_info.h"

#include <linux/can/netlink.h>
#include <linux/if_link.h>
#include <linux/netlink.h>
#include <linux/rtnetlink.h>
#include <net/if.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <vector>

namespace echosight::can {

namespace {

// Walks the attributes in [p, p + n); calls f(type, payload, payload_len) for each.
template <typename F>
bool for_each_attr(const std::uint8_t* p, std::size_t n, F&& f) {
  while (n >= sizeof(rtattr)) {
    rtattr a;
    std::memcpy(&a, p, sizeof a);
    if (a.rta_len < sizeof(rtattr) || a.rta_len > n) return false;
    f(a.rta_type & NLA_TYPE_MASK, p + RTA_LENGTH(0),
      static_cast<std::size_t>(a.rta_len - RTA_LENGTH(0)));
    const std::size_t step = RTA_ALIGN(a.rta_len);
    if (step >= n) break;
    p += step;
    n -= step;
  }
  return true;
}

std::uint32_t bitrate_of(const std::uint8_t* p, std::size_t n) {
  can_bittiming bt{};
  if (n < sizeof bt.bitrate) return 0;
  std::memcpy(&bt.bitrate, p, sizeof bt.bitrate);  // the first field
  return bt.bitrate;
}

}  // namespace

bool parse_can_link(const void* msg, std::size_t n, CanLinkInfo* out, std::string* error) {
  *out = CanLinkInfo{};
  const auto* base = static_cast<const std::uint8_t*>(msg);
  nlmsghdr h;
  if (n < sizeof h) {
    *error = "netlink answer too short";
    return false;
  }
  std::memcpy(&h, base, sizeof h);
  if (h.nlmsg_len > n || h.nlmsg_len < NLMSG_LENGTH(0)) {
    *error = "netlink answer with a bad length";
    return false;
  }
  if (h.nlmsg_type == NLMSG_ERROR) {
    nlmsgerr e{};
    if (h.nlmsg_len >= NLMSG_LENGTH(sizeof e)) std::memcpy(&e, base + NLMSG_LENGTH(0), sizeof e);
    *error = std::string("RTM_GETLINK: ") + std::strerror(-e.error);
    return false;
  }
  if (h.nlmsg_type != RTM_NEWLINK || h.nlmsg_len < NLMSG_LENGTH(sizeof(ifinfomsg))) {
    *error = "netlink answer is not a link message";
    return false;
  }
  const std::size_t attrs = NLMSG_LENGTH(0) + NLMSG_ALIGN(sizeof(ifinfomsg));
  if (attrs > h.nlmsg_len) {
    *error = "netlink link message without attributes";
    return false;
  }
  bool nested_ok = true;
  const bool top_ok = for_each_attr(
      base + attrs, h.nlmsg_len - attrs, [&](int type, const std::uint8_t* p, std::size_t len) {
        if (type != IFLA_LINKINFO) return;
        nested_ok &= for_each_attr(p, len, [&](int t, const std::uint8_t* q, std::size_t l) {
          if (t == IFLA_INFO_KIND) {
            const char* k = reinterpret_cast<const char*>(q);
            out->kind.assign(k, strnlen(k, l));
          } else if (t == IFLA_INFO_DATA) {
            nested_ok &= for_each_attr(q, l, [&](int c, const std::uint8_t* r, std::size_t rl) {
              if (c == IFLA_CAN_BITTIMING) out->bitrate = bitrate_of(r, rl);
              if (c == IFLA_CAN_DATA_BITTIMING) out->data_bitrate = bitrate_of(r, rl);
            });
          }
        });
      });
  const bool ok = top_ok && nested_ok;
  if (!ok) {
    *error = "netlink link message with a malformed attribute";
    return false;
  }
  return true;
}

bool query_can_link(const std::string& ifname, CanLinkInfo* out, std::string* error) {
  const unsigned idx = ::if_nametoindex(ifname.c_str());
  if (idx == 0) {
    *error = ifname + ": no such interface";
    return false;
  }
  const int s = ::socket(AF_NETLINK, SOCK_RAW | SOCK_CLOEXEC, NETLINK_ROUTE);
  if (s < 0) {
    *error = ifname + ": socket(AF_NETLINK): " + std::strerror(errno);
    return false;
  }
  struct {
    nlmsghdr h;
    ifinfomsg i;
  } req{};
  req.h.nlmsg_len = NLMSG_LENGTH(sizeof(ifinfomsg));
  req.h.nlmsg_type = RTM_GETLINK;
  req.h.nlmsg_flags = NLM_F_REQUEST;
  req.h.nlmsg_seq = 1;
  req.i.ifi_family = AF_UNSPEC;
  req.i.ifi_index = static_cast<int>(idx);
  std::vector<std::uint8_t> buf(16384);  // malloc alignment covers nlmsghdr
  ssize_t n = -1;
  if (::send(s, &req, req.h.nlmsg_len, 0) == static_cast<ssize_t>(req.h.nlmsg_len))
    n = ::recv(s, buf.data(), buf.size(), 0);
  const int err = errno;
  ::close(s);
  if (n < 0) {
    *error = ifname + ": RTM_GETLINK: " + std::strerror(err);
    return false;
  }
  if (!parse_can_link(buf.data(), static_cast<std::size_t>(n), out, error)) {
    *error = ifname + ": " + *error;
    return false;
  }
  return true;
}

std::string check_can_bitrates(const CanLinkInfo& info, std::uint32_t expect_bitrate,
                               std::uint32_t expect_data_bitrate) {
  if (info.kind == "vcan" || info.kind == "vxcan") return "";  // virtual: no bit rate
  if (info.kind != "can")
    return "not a CAN interface (link kind \"" + info.kind + "\"), so no bit rate to check";
  if (expect_bitrate != 0 && info.bitrate != expect_bitrate)
    return "bit rate " + std::to_string(info.bitrate) + " bit/s, poses.can_bitrate expects " +
           std::to_string(expect_bitrate);
  if (expect_data_bitrate != 0 && info.data_bitrate != expect_data_bitrate)
    return "CAN FD data bit rate " + std::to_string(info.data_bitrate) +
           " bit/s, poses.can_data_bitrate expects " + std::to_string(expect_data_bitrate);
  return "";
}

}  // namespace echosight::can
