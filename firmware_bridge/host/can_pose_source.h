#pragma once
// CanPoseSource: probe poses from the CAN firmware bridge, live (docs/can-protocol.md).
// The socket is a raw CAN socket on an interface (poses.can_interface / `can:IFACE`) or an
// already open packet socket (`can:fd:N`: one end of a socketpair the bridge simulator plays
// into). Each read() drains a recvmmsg batch through a BridgeLink (decode, validate, clock
// sync, frame-sync triggers) and returns the oldest queued pose or rejection; t_sample_ns is
// the bridge's sample time mapped onto CLOCK_MONOTONIC. Live: set_time_shift is ignored.
// The peer closing a socketpair ends the source (kEnd); a real interface never ends.
// On start the source sends HostCommand Start (a bridge that auto-starts ignores it).
//
// Contract: constructed on the main thread (throws std::runtime_error naming the interface);
// read() on the pose reader thread: no allocation, no locks, no exceptions.
#include <memory>
#include <string>

#include "firmware_bridge/host/bridge_link.h"
#include "firmware_bridge/host/socketcan.h"
#include "pipeline/sources/pose_source.h"

namespace echosight::can {

struct CanPoseOptions {
  std::string interface;         // "can0"; empty when fd is given
  int fd = -1;                   // an open socket (dup'ed; the caller keeps its own)
  double stall_timeout_s = 1.0;  // no frame for this long: counted as a silence
  // The interface's bit rates must be these (0: unchecked; vcan has none). Checked through
  // rtnetlink at construction (host/can_link_info.h); a mismatch throws naming both.
  std::uint32_t expect_bitrate = 0, expect_data_bitrate = 0;
  bool send_start = true;
  ClockOffsetEstimator::Params clock;
};

class CanPoseSource final : public PoseSource {
 public:
  explicit CanPoseSource(const CanPoseOptions& o);

  const char* name() const override { return "can"; }
  bool is_live() const override { return true; }
  void set_time_shift(TimeNs) override {}
  ReadResult read(PoseSample* out, PoseReject* why, std::uint64_t* where) noexcept override;
  bool set_can_record_tap(CanRecordTap* tap) override {
    tap_ = tap;
    return true;
  }
  std::vector<std::pair<std::string, std::uint64_t>> source_counters() const override;

  // Reads (keeping the poses and pulses for read(), which maps them with the settled clock)
  // until the clock has min_samples and a frame-sync pulse was seen (when need_trigger), or
  // timeout. True when both are there.
  bool wait_for_clock(int min_samples, bool need_trigger, double timeout_s);
  std::shared_ptr<TriggerTable> triggers() const { return link_.triggers(); }
  const BridgeLink& link() const { return link_; }
  const SocketCan& socket() const { return *sock_; }
  std::string address() const { return address_; }

 private:
  bool pump(int timeout_ms) noexcept;  // one batch into the link; false when the socket ended

  CanPoseOptions opt_;
  std::string address_;
  std::unique_ptr<SocketCan> sock_;
  BridgeLink link_;
  RxFrame batch_[SocketCan::kMaxBatch];
  CanRecordTap* tap_ = nullptr;
  TimeNs last_frame_ns_ = 0;
  bool silent_ = false, ended_ = false;
  std::atomic<std::uint64_t> silences_{0}, kernel_drops_{0}, bad_packets_{0};
};

}  // namespace echosight::can
