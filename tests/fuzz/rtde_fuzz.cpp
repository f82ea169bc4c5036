// Fuzz target: RTDE packets as a controller sends them (pipeline/sources/rtde/). The input is
// the controller's side of a session, byte for byte:
// 1. the framing alone: PacketReader fed in uneven chunks, every packet put through every
//    decoder (the contract: no read outside the buffer, garbage skipped, never stuck);
// 2. the client: RtdePoseSource's handshake (version, controller version, output recipe,
//    start) and then its data packages, over a socketpair whose far end holds the input and
//    then closes. A refused handshake is a std::runtime_error; the stream ends as a lost
//    connection (no reconnect: the back-off is set beyond the run).
#include <fcntl.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <cstring>
#include <iterator>
#include <stdexcept>

#include "pipeline/sources/rtde/rtde_pose_source.h"
#include "pipeline/sources/rtde/rtde_protocol.h"
#include "tests/fuzz/fuzz_support.h"

namespace {

using namespace echosight;

void framing(const std::uint8_t* data, std::size_t size) {
  static rtde::PacketReader reader;  // 8 KB: not on the fuzzer's stack each time
  reader.clear();
  static constexpr std::size_t kChunks[] = {1, 7, 64, 3, 1000, 2};
  std::size_t at = 0, k = 0;
  for (int guard = 0; guard < 1'000'000; ++guard) {
    if (at < size) {
      const std::size_t n = std::min<std::size_t>(
          {kChunks[k++ % std::size(kChunks)], size - at, reader.write_space()});
      std::memcpy(reader.write_ptr(), data + at, n);
      reader.commit(n);
      at += n;
    }
    rtde::PacketView p;
    const rtde::RtdeParseError e = reader.next(&p);
    if (e == rtde::RtdeParseError::kNeedMore) {
      if (at >= size) break;
      continue;
    }
    if (e != rtde::RtdeParseError::kNone) continue;
    std::uint8_t u8;
    std::uint16_t u16;
    rtde::ControllerVersion v;
    double f;
    std::string_view s;
    rtde::TextMessage m;
    (void)rtde::decode_u8(p, &u8);
    (void)rtde::decode_u16(p, &u16);
    (void)rtde::decode_controller_version(p, &v);
    if (rtde::decode_setup_outputs(p, &f, &s)) (void)rtde::type_size(s);
    if (rtde::decode_setup_outputs_reply(p, &u8, &s)) (void)rtde::type_size(s);
    (void)rtde::decode_text_message(p, &m);
  }
}

void session(const std::uint8_t* data, std::size_t size) {
  int sv[2];
  if (::socketpair(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0, sv) != 0) std::abort();
  // The controller's bytes wait in the socket; what does not fit (beyond ~200 KB) is left out.
  ::fcntl(sv[1], F_SETFL, O_NONBLOCK);
  for (std::size_t done = 0; done < size;) {
    const ssize_t n = ::write(sv[1], data + done, size - done);
    if (n <= 0) break;
    done += static_cast<std::size_t>(n);
  }
  ::shutdown(sv[1], SHUT_WR);
  RtdeOptions o;
  o.host = "fuzz.invalid";
  o.connect_timeout_s = 0.2;  // a bound only: the closed far end ends every wait at once
  o.stall_timeout_s = 0.2;
  o.reconnect_min_s = o.reconnect_max_s = 1e6;
  RtdePoseSource src(o);
  try {
    src.connect_fd(sv[0]);
  } catch (const std::runtime_error&) {
    ::close(sv[1]);
    return;
  }
  PoseSample s;
  PoseReject why;
  std::uint64_t where;
  for (int i = 0; i < 100000; ++i) {
    const PoseSource::ReadResult r = src.read(&s, &why, &where);
    if (r == PoseSource::ReadResult::kRetry && src.counters().drops.load() > 0) break;
    if (r == PoseSource::ReadResult::kEnd) break;
  }
  ::close(sv[1]);
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  framing(data, size);
  session(data, size);
  return 0;
}
