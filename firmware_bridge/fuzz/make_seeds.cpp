// The fuzz target's seed corpus: real bridge traffic from the firmware core (core/bridge_core.h)
// in the target's input layout (fuzz/can_fuzz_one.h), so the fuzzer starts from frames whose
// CRCs and counters are right and mutates from there instead of having to find them.
// Usage: can_fuzz_seeds DIR   (scripts/fuzz-can runs it; the files are not kept in the repo)
//
// Seeds: classic and CAN FD pose streams with sync pulses, time sync and heartbeats; the same
// with each injected fault; host commands; single candump lines (classic, FD, error frame); and
// kernel wire frames (16 and 72 bytes).
#include <cmath>
#include <cstdio>
#include <cstring>
#include <string>

#include "firmware_bridge/core/bridge_core.h"
#include "firmware_bridge/fuzz/can_fuzz_one.h"
#include "firmware_bridge/host/candump_log.h"
#include "firmware_bridge/host/socketcan.h"

using namespace echosight::can;

namespace {

constexpr std::size_t kSeedCap = 4096;  // the script's -max_len

bool write_file(const std::string& path, const void* data, std::size_t n) {
  std::FILE* f = std::fopen(path.c_str(), "wb");
  if (f == nullptr) {
    std::fprintf(stderr, "can_fuzz_seeds: cannot write %s\n", path.c_str());
    return false;
  }
  const bool ok = std::fwrite(data, 1, n, f) == n;
  return std::fclose(f) == 0 && ok;
}

// steps of the bridge's main loop at 2 ms (pose rate 500 Hz) from 1 s after boot; a fault armed
// at step 3 when fault < Fault::kCount.
std::size_t traffic(bool fd, int fault, int steps, std::uint8_t* out, CanFrame* first) {
  BridgeConfig cfg;
  cfg.fd_pose = fd;
  cfg.pose_rate_hz = 500;
  cfg.time_sync_period_us = 10'000;  // several in one seed
  cfg.heartbeat_period_us = 20'000;
  BridgeCore core(cfg);
  std::size_t used = 0;
  bool have_first = false;
  for (int k = 0; k < steps; ++k) {
    const std::uint64_t now = 1'000'000 + static_cast<std::uint64_t>(k) * 2000;
    if (k == 3 && fault < static_cast<int>(Fault::kCount))
      core.inject(static_cast<Fault>(fault),
                  static_cast<Fault>(fault) == Fault::kClockStep
                      ? -200'000
                      : (fault >= static_cast<int>(Fault::kBusOff) ? 5000 : 2));
    PoseReading p;
    p.sample_us = now;
    p.position_m[0] = 0.4 + 1e-3 * k;
    p.position_m[1] = -0.2;
    p.position_m[2] = 0.3 - 2e-4 * k;
    p.orientation_xyzw[0] = std::sin(0.01 * k);
    p.orientation_xyzw[3] = std::cos(0.01 * k);
    BridgeInputs in;
    in.pose = &p;
    in.sync_pulse = k % 3 == 0;
    CanFrame frames[BridgeCore::kMaxOut];
    const int n = core.step(now, in, frames, BridgeCore::kMaxOut);
    for (int i = 0; i < n; ++i) {
      if (!can_fuzz_append(frames[i], out, kSeedCap, &used)) return used;
      if (!have_first && !frames[i].is_error()) {
        *first = frames[i];
        have_first = true;
      }
    }
  }
  return used;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 2 || std::strcmp(argv[1], "--help") == 0) {
    std::fprintf(stderr, "usage: can_fuzz_seeds DIR  (writes the CAN decoder's seed corpus)\n");
    return 2;
  }
  const std::string dir = argv[1];
  static std::uint8_t buf[kSeedCap];
  int files = 0;
  bool ok = true;
  CanFrame classic_frame, fd_frame;
  for (int fd = 0; fd < 2; ++fd) {
    for (int fault = 0; fault <= static_cast<int>(Fault::kCount); ++fault) {
      CanFrame first;
      const std::size_t n = traffic(fd != 0, fault, 12, buf, &first);
      (fd ? fd_frame : classic_frame) = first;
      const std::string name =
          std::string(fd ? "fd_" : "classic_") + (fault < static_cast<int>(Fault::kCount)
                                                      ? fault_name(static_cast<Fault>(fault))
                                                      : "clean");
      ok &= write_file(dir + "/" + name + ".bin", buf, n);
      ++files;
    }
  }
  // A host command (Start) as the bridge would receive it: the decoder must ignore it.
  {
    CanFrame cmd;
    const MessageDef& m = *find_message(id::kHostCommand);
    begin_frame(m, &cmd);
    protect_frame(m, 0, &cmd);
    std::size_t used = 0;
    can_fuzz_append(cmd, buf, kSeedCap, &used);
    ok &= write_file(dir + "/host_command.bin", buf, used);
    ++files;
  }
  // candump lines and kernel wire frames.
  LogRecord r;
  r.t_ns = 1436509052249713000LL;
  const CanFrame* lines[] = {&classic_frame, &fd_frame};
  for (int i = 0; i < 2; ++i) {
    r.frame = *lines[i];
    char line[256];
    const int n = format_candump(r, line, sizeof line);
    ok &= write_file(dir + "/candump_" + std::to_string(i) + ".txt", line,
                     static_cast<std::size_t>(n));
    std::uint8_t wire[72];
    const int w = SocketCan::to_wire(*lines[i], wire);
    ok &=
        write_file(dir + "/wire_" + std::to_string(i) + ".bin", wire, static_cast<std::size_t>(w));
    files += 2;
  }
  r.frame = CanFrame{};
  r.frame.flags = CanFrame::kError;
  r.frame.id = err::kBusOff | err::kController;
  r.frame.len = 8;
  char line[256];
  const int n = format_candump(r, line, sizeof line);
  ok &= write_file(dir + "/candump_error.txt", line, static_cast<std::size_t>(n));
  ++files;
  std::printf("can_fuzz_seeds: %d seeds in %s\n", files, dir.c_str());
  return ok ? 0 : 1;
}
