#pragma once
// RtdePoseSource: FlangeToBase (or TCPToBase, see docs/ur-rtde.md) poses streamed live from a
// Universal Robots controller over RTDE (TCP port 30004, protocol version 2).
//
// Handshake (connect(), blocking with a deadline): request protocol version 2; read the
// controller version (major 3 = CB3 -> 125 Hz, major >= 5 = e-Series -> 500 Hz unless
// frequency_hz is set); set up the output recipe `timestamp,actual_TCP_pose,actual_q` (+ any
// extra_outputs); start. A refused version, an unknown field ("NOT_FOUND") or a refused start
// is a clear error naming the address and the field.
// Streaming (read(), pose reader thread): non-blocking reads with a short poll, no allocation,
// no locks, no exceptions. Each data package -> PoseSample: position = actual_TCP_pose x y z,
// orientation = Rodrigues(rx ry rz), t_sample_ns = the controller `timestamp` mapped onto
// host CLOCK_MONOTONIC by a ClockOffsetEstimator fed with the kernel's receive time of the
// packet (SO_TIMESTAMPNS), seq = running package number. Live: set_time_shift is ignored.
// Faults: garbage / oversized / wrong-size packets are rejected as PoseReject::kMalformed
// (where = packet number) and the stream resynchronises; a closed connection, a read error or
// no data for stall_timeout_s drops the connection and read() reconnects with exponential
// back-off (reconnect_min_s doubling up to reconnect_max_s). Everything is counted (Counters).
// Destruction sends PAUSE and closes.
#include <atomic>
#include <cstdint>
#include <memory>
#include <string>

#include "pipeline/sources/clock_offset_estimator.h"
#include "pipeline/sources/pose_source.h"
#include "pipeline/sources/rtde/rtde_address.h"
#include "pipeline/sources/rtde/rtde_options.h"
#include "pipeline/sources/rtde/rtde_protocol.h"

namespace echosight {

class RtdePoseSource final : public PoseSource {
 public:
  struct Counters {
    std::atomic<std::uint64_t> packets{0};    // whole packets framed
    std::atomic<std::uint64_t> poses{0};      // data packages turned into poses
    std::atomic<std::uint64_t> malformed{0};  // garbage stretches, wrong-size packages
    std::atomic<std::uint64_t> oversized{0};  // packets above rtde::kMaxPacketSize
    std::atomic<std::uint64_t> skipped{0};    // packages the controller timestamps say are missing
    std::atomic<std::uint64_t> late{0};       // received more than late_s after the sample
    std::atomic<std::uint64_t> drops{0};      // connections lost (closed, error, stall)
    std::atomic<std::uint64_t> connects{0};   // successful handshakes
    std::atomic<std::uint64_t> connect_failures{0};
    std::atomic<std::uint64_t> text_messages{0};
    std::atomic<std::uint64_t> clock_resets{0};
  };

  explicit RtdePoseSource(const RtdeOptions& options,
                          const ClockOffsetEstimator::Params& clock = {});
  ~RtdePoseSource() override;

  // Connects and runs the handshake now; throws std::runtime_error with the reason. The
  // factory calls it so a wrong address or recipe fails at start-up, not in the pose thread.
  void connect();
  // The same handshake on a stream socket the caller has connected (a socketpair in tests and
  // the RTDE fuzz target: tests/fuzz/rtde_fuzz.cpp); takes ownership of fd. A lost connection
  // is then re-made to the configured host, as after connect().
  void connect_fd(int fd);
  // Reads packages (kept for read()) until the clock estimator has min_samples or timeout;
  // the kept poses are then re-stamped with the settled estimate. True when it has them.
  bool wait_for_clock(int min_samples, double timeout_s);
  // Host CLOCK_MONOTONIC of a controller time (seconds); false before the first package.
  bool controller_to_host_ns(double controller_s, TimeNs* host_ns) const noexcept;

  const char* name() const override { return "rtde"; }
  bool is_live() const override { return true; }
  void set_time_shift(TimeNs) override {}  // live: the controller clock maps onto the host's
  ReadResult read(PoseSample* out, PoseReject* why, std::uint64_t* where) noexcept override;

  const Counters& counters() const { return counters_; }
  std::vector<std::pair<std::string, std::uint64_t>> source_counters() const override;
  const rtde::ControllerVersion& controller_version() const { return version_; }
  double frequency_hz() const { return frequency_; }
  const ClockOffsetEstimator& clock() const { return clock_; }
  // The last connection problem or controller text message (for logs; read after the run).
  std::string last_error() const { return last_error_; }
  std::string address() const;

 private:
  enum class Poll { kPacket, kRejected, kNothing, kLost };
  bool open_and_handshake(std::string* error);
  bool start_on(int fd, std::string* error);  // socket options, then the handshake
  void count_connect(bool ok, const std::string& error);
  bool handshake(std::string* error);  // on a connected fd_
  ReadResult read_live(PoseSample* out, PoseReject* why, std::uint64_t* where) noexcept;
  bool send_all(const std::uint8_t* p, std::size_t n) noexcept;
  bool wait_reply(std::uint8_t type, rtde::PacketView* out, TimeNs deadline, std::string* error);
  Poll poll_packet(rtde::PacketView* out, int timeout_ms) noexcept;
  bool receive(int timeout_ms, bool* lost) noexcept;
  void drop_connection(const char* why) noexcept;
  bool try_reconnect() noexcept;
  ReadResult handle_data(const rtde::PacketView& p, TimeNs recv_ns, PoseSample* out,
                         PoseReject* why, std::uint64_t* where) noexcept;
  void set_error(const char* fmt, ...) noexcept __attribute__((format(printf, 2, 3)));

  RtdeOptions opt_;
  int fd_ = -1;
  rtde::PacketReader reader_;
  rtde::ControllerVersion version_;
  double frequency_ = 0;
  std::uint8_t recipe_id_ = 0;
  std::size_t data_size_ = 0;                    // expected payload of a data package
  std::size_t off_timestamp_ = 0, off_tcp_ = 0;  // field offsets in the payload (after the id)
  ClockOffsetEstimator clock_;
  TimeNs last_recv_ns_ = 0;  // kernel receive time of the newest bytes
  TimeNs last_data_ns_ = 0;  // host time data last arrived (stall detection)
  TimeNs last_controller_ns_ = -1;
  std::uint64_t packet_no_ = 0, seq_ = 0;
  TimeNs next_attempt_ns_ = 0;
  double backoff_s_ = 0;
  // Packages read by wait_for_clock() before the pipeline started: replayed by read().
  static constexpr int kBacklog = 1024;
  struct Held {
    PoseSample pose;
    PoseReject why;
    std::uint64_t where;
    ReadResult result;
    TimeNs controller_ns;
  };
  std::unique_ptr<Held[]> backlog_;
  int backlog_n_ = 0, backlog_pos_ = 0;
  char last_error_[256] = "";
  Counters counters_;
};

}  // namespace echosight
