#include "firmware_bridge/simulator/bridge_sim.h"

#include <algorithm>
#include <cmath>
#include <string>

#include "firmware_bridge/host/candump_log.h"
#include "firmware_bridge/host/socketcan.h"
#include "pipeline/runtime/timed_spec.h"

namespace echosight::can {

bool parse_scheduled_fault(const std::string& s, ScheduledFault* out, std::string* error) {
  TimedSpec spec;
  if (!parse_timed_spec(s, &spec, error)) {
    *error = "fault " + *error;
    return false;
  }
  if (!parse_fault(spec.name.c_str(), &out->fault)) {
    *error = "fault \"" + s + "\": unknown fault \"" + spec.name +
             "\" (bad_crc, repeat_counter, skip_counter, short_dlc, unknown_id, error_frame, "
             "bus_off, clock_step, silence)";
    return false;
  }
  out->t_s = spec.t_s;
  out->arg = 1;
  if (out->fault == Fault::kBusOff || out->fault == Fault::kSilence) out->arg = 500'000;
  if (out->fault == Fault::kClockStep) out->arg = 100'000;
  double arg = 0;
  if (spec.arg && (!parse_spec_number(*spec.arg, &arg) || arg != std::floor(arg))) {
    *error = "fault \"" + s + "\": the argument must be a whole number";
    return false;
  }
  if (spec.arg) out->arg = static_cast<long long>(arg);
  return true;
}

BridgeSim::BridgeSim(const BridgeSimOptions& options)
    : opt_(options), poses_(options.sim), core_(options.bridge) {
  std::stable_sort(opt_.faults.begin(), opt_.faults.end(),
                   [](const ScheduledFault& a, const ScheduledFault& b) { return a.t_s < b.t_s; });
  const Simulation& s = *opt_.sim;
  const TimeNs last_pose = s.pose_count() > 0 ? s.pose_time_ns(s.pose_count() - 1) : 0;
  end_ns_ = opt_.duration_s > 0 ? ns_from_seconds(opt_.duration_s) : last_pose + 200'000'000;
  next_ns_ = 0;
}

std::uint64_t BridgeSim::bridge_timer_us(TimeNs t_ns) const noexcept {
  const double us = static_cast<double>(t_ns) * 1e-3 * (1.0 + opt_.drift_ppm * 1e-6);
  return opt_.boot_us + static_cast<std::uint64_t>(std::llround(us));
}

void BridgeSim::receive(const CanFrame& f) noexcept {
  if (rx_n_ < 8) rx_[rx_n_++] = f;
}

int BridgeSim::next(Emitted* out) noexcept {
  const TimeNs t = next_ns_;
  if (t > end_ns_) return -1;
  const Simulation& s = *opt_.sim;
  while (next_fault_ < opt_.faults.size() && ns_from_seconds(opt_.faults[next_fault_].t_s) <= t) {
    core_.inject(opt_.faults[next_fault_].fault, opt_.faults[next_fault_].arg);
    ++next_fault_;
  }
  BridgeInputs in;
  PoseReading reading;
  if (next_pose_ < s.pose_count() && s.pose_time_ns(next_pose_) <= t) {
    PoseSample p;
    poses_.sample(next_pose_, &p);
    reading.sample_us = bridge_timer_us(s.pose_time_ns(next_pose_));
    for (int a = 0; a < 3; ++a) reading.position_m[a] = p.position_m[a];
    for (int a = 0; a < 4; ++a) reading.orientation_xyzw[a] = p.orientation_xyzw[a];
    in.pose = &reading;
    ++next_pose_;
  }
  if (next_frame_ < s.frame_count() && s.frame_time_ns(next_frame_) <= t) {
    in.sync_pulse = true;
    ++next_frame_;
  }
  in.rx = rx_;
  in.rx_count = rx_n_;
  CanFrame frames[kMaxPerStep];
  const int n = core_.step(bridge_timer_us(t), in, frames, kMaxPerStep);
  rx_n_ = 0;
  for (int i = 0; i < n; ++i) out[i] = Emitted{frames[i], t};
  // Next event: the next pose, sync edge or tick, whichever is first.
  if (t >= next_tick_) next_tick_ = t + static_cast<TimeNs>(opt_.tick_us * 1000);
  TimeNs nx = next_tick_;
  if (next_pose_ < s.pose_count()) nx = std::min(nx, s.pose_time_ns(next_pose_));
  if (next_frame_ < s.frame_count()) nx = std::min(nx, s.frame_time_ns(next_frame_));
  next_ns_ = std::max(nx, t + 1);
  return n;
}

std::uint64_t write_candump(BridgeSim* sim, std::FILE* out, const CandumpWriteOptions& o) {
  std::uint64_t written = 0, rng = o.seed * 0x9E3779B97F4A7C15ULL + 1;
  BridgeSim::Emitted em[BridgeSim::kMaxPerStep];
  char line[256];
  TimeNs last = 0;
  while (true) {
    const int n = sim->next(em);
    if (n < 0) break;
    for (int i = 0; i < n; ++i) {
      rng ^= rng << 13;
      rng ^= rng >> 7;
      rng ^= rng << 17;
      const double u = static_cast<double>(rng >> 11) * (1.0 / 9007199254740992.0);
      LogRecord r;
      std::snprintf(r.iface, sizeof r.iface, "%s", o.iface);
      r.frame = em[i].frame;
      // Receive stamps of one bus never go backwards (frames queue behind each other).
      r.t_ns = std::max(
          o.epoch_ns + em[i].t_ns + static_cast<TimeNs>((o.latency_us + u * o.jitter_us) * 1e3),
          last + 1000);
      last = r.t_ns;
      if (format_candump(r, line, sizeof line) > 0) {
        std::fputs(line, out);
        std::fputc('\n', out);
        ++written;
      }
    }
  }
  return written;
}

std::uint64_t play_fd(BridgeSim* sim, int fd, TimeNs start_ns, const std::atomic<bool>* stop) {
  SocketCan sock(fd, /*own=*/false);
  std::uint64_t sent = 0;
  BridgeSim::Emitted em[BridgeSim::kMaxPerStep];
  RxFrame rx[8];
  while (!(stop && stop->load(std::memory_order_relaxed))) {
    const TimeNs due = start_ns + sim->next_time_ns();
    if (due > monotonic_ns()) {
      timespec ts{static_cast<time_t>(due / kNsPerSecond), static_cast<long>(due % kNsPerSecond)};
      while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr) != 0) {
      }
    }
    const int got = sock.receive(rx, 8, 0);  // host commands, if any
    for (int i = 0; i < got; ++i) sim->receive(rx[i].frame);
    const int n = sim->next(em);
    if (n < 0) break;
    for (int i = 0; i < n; ++i) {
      if (!sock.send(em[i].frame)) return sent;
      ++sent;
    }
  }
  return sent;
}

}  // namespace echosight::can
