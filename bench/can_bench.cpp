// echosight_bench_can: the CAN bridge's host side.
// - can_decode_frames: frames/s through BridgeLink::handle (decode, E2E check, range checks,
//   classic pose assembly, clock estimator, queue) on one pinned core, for the bridge's real
//   traffic (BridgeCore output at 500 Hz poses, 60 Hz pulses, 10 Hz time sync), classic and
//   CAN FD poses. Anchor: the E2E CRC check alone over the same frames (the floor any decoder
//   pays).
// - can_rx_to_sync_latency_p50 / _p99: from the kernel receive stamp (SO_TIMESTAMPNS) of a
//   pose's last frame to the pose being pushed into the synchronizer's pose ring, with the
//   bridge simulator's frames arriving over an AF_UNIX SOCK_SEQPACKET socketpair at 500 Hz in
//   real time and CanPoseSource read by a loop like the pose reader stage's.
#include <sched.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <thread>
#include <vector>

#include "bench/bench_common.h"
#include "firmware_bridge/core/bridge_core.h"
#include "firmware_bridge/core/e2e.h"
#include "firmware_bridge/host/bridge_link.h"
#include "firmware_bridge/host/can_pose_source.h"
#include "firmware_bridge/simulator/bridge_sim.h"
#include "pipeline/runtime/spsc_ring.h"

using namespace echosight;
using namespace echosight::bench;
using namespace echosight::can;

namespace {

std::vector<CanFrame> traffic(bool fd, int seconds) {
  BridgeConfig cfg;
  cfg.fd_pose = fd;
  cfg.pose_rate_hz = 500;
  BridgeCore core(cfg);
  std::vector<CanFrame> out;
  for (std::uint64_t t = 1'000'000; t < 1'000'000 + static_cast<std::uint64_t>(seconds) * 1'000'000;
       t += 2000) {
    PoseReading p;
    p.sample_us = t;
    p.position_m[0] = 0.3 + 1e-6 * static_cast<double>(t % 100000);
    p.orientation_xyzw[0] = 1;
    BridgeInputs in;
    in.pose = &p;
    in.sync_pulse = (t / 2000) % 8 == 0;
    CanFrame f[BridgeCore::kMaxOut];
    const int n = core.step(t, in, f, BridgeCore::kMaxOut);
    out.insert(out.end(), f, f + n);
  }
  return out;
}

double decode_rate(const std::vector<CanFrame>& frames, int reps, std::uint64_t* poses) {
  double best = 0;
  for (int r = 0; r < reps; ++r) {
    BridgeLink link;
    BridgeLink::Entry e;
    const TimeNs t0 = monotonic_ns();
    TimeNs rx = 1'000'000'000;
    for (const CanFrame& f : frames) {
      link.handle(f, rx += 100'000);
      while (link.pop(&e)) {
      }
    }
    const double s = seconds_from_ns(monotonic_ns() - t0);
    best = std::max(best, static_cast<double>(frames.size()) / s);
    *poses = link.decoder().stats().poses.load();
  }
  return best;
}

double crc_rate(const std::vector<CanFrame>& frames, int reps) {
  double best = 0;
  volatile unsigned sink = 0;
  for (int r = 0; r < reps; ++r) {
    const TimeNs t0 = monotonic_ns();
    unsigned ok = 0;
    for (const CanFrame& f : frames) {
      const MessageDef* m = find_message(f.id);
      ok += m && e2e_crc(m->data_id, f.data, f.len) == f.data[0];
    }
    sink = sink + ok;
    best =
        std::max(best, static_cast<double>(frames.size()) / seconds_from_ns(monotonic_ns() - t0));
  }
  return best;
}

}  // namespace

int main(int argc, char** argv) {
  BenchArgs args = parse_bench_args(&argc, argv);
  if (args.help) {
    std::printf(
        "echosight_bench_can: CAN bridge decode rate and receive-to-synchronizer latency\n%s",
        common_usage());
    return 0;
  }
  double seconds = 5;
  for (int i = 1; i < argc; ++i)
    if (std::string(argv[i]) == "--latency-seconds" && i + 1 < argc) seconds = std::atof(argv[++i]);

  cpu_set_t all;
  CPU_ZERO(&all);
  const bool have_mask = sched_getaffinity(0, sizeof all, &all) == 0;
  const int core = pin_to_one_core(args.core);
  // Decode rate, classic and FD.
  const auto classic = traffic(false, 20), fd = traffic(true, 20);
  std::uint64_t poses_classic = 0, poses_fd = 0;
  const double rate_classic = decode_rate(classic, 5, &poses_classic);
  const double rate_fd = decode_rate(fd, 5, &poses_fd);
  const double crc_classic = crc_rate(classic, 5);
  Comparison d = make_comparison("can_decode_frames", "frames/s", "higher", rate_classic);
  d.anchors.emplace_back("e2e_crc_check_only", crc_classic);
  d.description =
      "bridge frames through BridgeLink::handle (decode, E2E, ranges, pose assembly, clock "
      "estimator, queue), classic 4-frame poses at 500 Hz + pulses + time sync; one pinned core";
  d.details.emplace_back("frames", std::to_string(classic.size()));
  d.details.emplace_back("poses", std::to_string(poses_classic));
  d.details.emplace_back("poses_per_s",
                         json_number(rate_classic * static_cast<double>(poses_classic) /
                                     static_cast<double>(classic.size())));
  d.details.emplace_back("fd_frames_per_s", json_number(rate_fd));
  d.details.emplace_back("fd_poses_per_s", json_number(rate_fd * static_cast<double>(poses_fd) /
                                                       static_cast<double>(fd.size())));
  d.details.emplace_back("pinned_cpu", std::to_string(core));
  write_comparison(args.out_dir, d);

  // Latency: bridge simulator -> socketpair -> CanPoseSource -> pose ring. Unpinned again, so
  // the bridge's thread and the reader do not share one core.
  if (have_mask) sched_setaffinity(0, sizeof all, &all);
  SimConfig sc = quick_sim_config();
  sc.pose_rate_hz = 500;
  sc.noise = false;
  BridgeSimOptions o;
  o.sim = Simulation::create(sc);
  o.bridge.pose_rate_hz = 500;
  o.duration_s = seconds;
  BridgeSim bridge(o);
  int sv[2];
  if (::socketpair(AF_UNIX, SOCK_SEQPACKET, 0, sv) != 0) {
    std::perror("socketpair");
    return 1;
  }
  std::atomic<bool> stop{false};
  std::thread player([&] {
    play_fd(&bridge, sv[0], monotonic_ns() + 20'000'000, &stop);
    ::shutdown(sv[0], SHUT_RDWR);
  });
  CanPoseOptions po;
  po.fd = sv[1];
  po.send_start = false;
  CanPoseSource src(po);
  SpscRing<PoseSample> ring(1024);  // rings.poses' default
  std::vector<double> lat_us;
  lat_us.reserve(static_cast<std::size_t>(seconds * 600) + 1000);
  PoseSample p;
  PoseReject why;
  std::uint64_t where;
  while (true) {
    const PoseSource::ReadResult r = src.read(&p, &why, &where);
    if (r == PoseSource::ReadResult::kEnd) break;
    if (r != PoseSource::ReadResult::kPose) continue;
    const TimeNs rx = p.t_published_ns;  // the kernel stamp of the pose's last frame
    if (!ring.try_push(p)) break;
    lat_us.push_back(static_cast<double>(monotonic_ns() - rx) * 1e-3);
    ring.pop();  // the synchronizer's side, here only to keep the ring from filling
  }
  stop = true;
  player.join();
  ::close(sv[0]);
  ::close(sv[1]);
  std::sort(lat_us.begin(), lat_us.end());
  auto pct = [&](double q) {
    return lat_us.empty()
               ? 0.0
               : lat_us[std::min(lat_us.size() - 1,
                                 static_cast<std::size_t>(q * static_cast<double>(lat_us.size())))];
  };
  for (auto [name, q] : {std::pair<const char*, double>{"can_rx_to_sync_latency_p50", 0.5},
                         std::pair<const char*, double>{"can_rx_to_sync_latency_p99", 0.99}}) {
    Comparison c = make_comparison(name, "us", "lower", pct(q));
    c.description =
        "kernel receive stamp (SO_TIMESTAMPNS) of a pose's last frame to the pose pushed into the "
        "synchronizer's pose ring; bridge simulator at 500 Hz over an AF_UNIX SOCK_SEQPACKET "
        "socketpair, real time, CanPoseSource polling with recvmmsg";
    c.details.emplace_back("poses", std::to_string(lat_us.size()));
    c.details.emplace_back("max_us", json_number(lat_us.empty() ? 0 : lat_us.back()));
    c.details.emplace_back("seconds", json_number(seconds));
    write_comparison(args.out_dir, c);
  }
  return 0;
}
