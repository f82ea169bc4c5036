#include "firmware_bridge/host/can_pose_source.h"

#include <unistd.h>

#include <cstring>
#include <stdexcept>

#include "firmware_bridge/core/e2e.h"
#include "firmware_bridge/core/protocol.h"
#include "firmware_bridge/host/can_link_info.h"

namespace echosight::can {

CanPoseSource::CanPoseSource(const CanPoseOptions& o) : opt_(o), link_(o.clock) {
  int fd = -1;
  if (o.fd >= 0) {
    fd = ::dup(o.fd);
    if (fd < 0)
      throw std::runtime_error("poses can:fd:" + std::to_string(o.fd) + ": not an open descriptor");
    address_ = "fd:" + std::to_string(o.fd);
  } else {
    std::string error;
    fd = SocketCan::open_interface(o.interface, &error);
    if (fd < 0) throw std::runtime_error("poses can:" + o.interface + ": " + error);
    address_ = o.interface;
    if (o.expect_bitrate != 0 || o.expect_data_bitrate != 0) {
      CanLinkInfo info;
      std::string why;
      if (!query_can_link(o.interface, &info, &error))
        why = error;
      else
        why = check_can_bitrates(info, o.expect_bitrate, o.expect_data_bitrate);
      if (!why.empty()) {
        ::close(fd);
        throw std::runtime_error("poses can:" + o.interface + ": " + why);
      }
    }
  }
  sock_ = std::make_unique<SocketCan>(fd, true);
  if (o.send_start) {
    const MessageDef& m = *find_message(id::kHostCommand);
    CanFrame f;
    begin_frame(m, &f);
    set_raw(f.data, m.signals[sig::kCommand], static_cast<std::int64_t>(Command::kStart));
    protect_frame(m, 0, &f);
    sock_->send(f);
  }
  last_frame_ns_ = monotonic_ns();
}

bool CanPoseSource::pump(int timeout_ms) noexcept {
  if (ended_) return false;
  const int n = sock_->receive(batch_, SocketCan::kMaxBatch, timeout_ms);
  if (n < 0) {
    ended_ = true;
    return false;
  }
  kernel_drops_.store(sock_->kernel_drops(), std::memory_order_relaxed);
  bad_packets_.store(sock_->bad_packets(), std::memory_order_relaxed);
  const TimeNs now = monotonic_ns();
  if (n == 0) {
    if (!silent_ && now - last_frame_ns_ > ns_from_seconds(opt_.stall_timeout_s)) {
      silent_ = true;
      silences_.store(silences_.load(std::memory_order_relaxed) + 1, std::memory_order_relaxed);
    }
    return true;
  }
  silent_ = false;
  last_frame_ns_ = now;
  for (int i = 0; i < n; ++i) {
    link_.handle(batch_[i].frame, batch_[i].rx_ns);
    if (tap_) {
      RawCanFrame* r = tap_->ring.claim();
      if (r == nullptr) {
        tap_->missed.fetch_add(1, std::memory_order_relaxed);
        continue;
      }
      const CanFrame& f = batch_[i].frame;
      r->rx_ns = batch_[i].rx_ns;
      r->id = f.id;
      r->flags = f.flags;
      r->len = f.len > CanFrame::kMaxData ? CanFrame::kMaxData : f.len;
      std::memcpy(r->data, f.data, r->len);
      tap_->ring.publish();
    }
  }
  return true;
}

bool CanPoseSource::wait_for_clock(int min_samples, bool need_trigger, double timeout_s) {
  const TimeNs deadline = monotonic_ns() + ns_from_seconds(timeout_s);
  while (monotonic_ns() < deadline) {
    const bool clock_ok = link_.clock().samples() >= static_cast<std::uint64_t>(min_samples);
    if (clock_ok && (!need_trigger || link_.decoder().stats().frame_syncs.load() > 0)) return true;
    if (link_.queued() > BridgeLink::kQueue - 2 * SocketCan::kMaxBatch) return false;
    if (!pump(10)) return false;
  }
  return false;
}

PoseSource::ReadResult CanPoseSource::read(PoseSample* out, PoseReject* why,
                                           std::uint64_t* where) noexcept {
  BridgeLink::Entry e;
  if (!link_.pop(&e)) {
    if (!pump(5) && link_.queued() == 0) return ReadResult::kEnd;
    if (!link_.pop(&e)) return ReadResult::kRetry;
  }
  if (e.result == ReadResult::kRejected) {
    *why = e.why;
    if (where) *where = e.where;
    return ReadResult::kRejected;
  }
  *out = e.pose;
  return ReadResult::kPose;
}

std::vector<std::pair<std::string, std::uint64_t>> CanPoseSource::source_counters() const {
  auto v = link_.counters();
  v.emplace_back("silences", silences_.load(std::memory_order_relaxed));
  v.emplace_back("kernel_drops", kernel_drops_.load(std::memory_order_relaxed));
  v.emplace_back("bad_packets", bad_packets_.load(std::memory_order_relaxed));
  return v;
}

}  // namespace echosight::can
