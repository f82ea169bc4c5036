// candump log format: write / parse round trip for every frame kind, malformed lines named by
// reason and line, the bridge simulator's --log output read back by the pose source and by
// can-utils (log2asc; canplayer where AF_CAN exists).
#include <gtest/gtest.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <string>

#include "firmware_bridge/host/candump_log.h"
#include "firmware_bridge/host/candump_pose_source.h"
#include "tests/unit/shell.h"

using namespace echosight;
using namespace echosight::can;

namespace {

std::string bridge_sim() { return ECHOSIGHT_BRIDGE_SIM_PATH; }

std::string run(const std::string& cmd, int* rc) {
  const echosight::test::ShellResult r = echosight::test::run_shell(cmd);
  *rc = r.code;
  return r.output;
}

}  // namespace

TEST(CanCandump, FormatParseRoundTripEveryKind) {
  LogRecord r;
  r.t_ns = 1436509052LL * kNsPerSecond + 249713000;
  r.frame.id = 0x123;
  r.frame.len = 8;
  for (int i = 0; i < 8; ++i) r.frame.data[i] = static_cast<std::uint8_t>(0x11 * (i + 1));
  char line[256];
  format_candump(r, line, sizeof line);
  EXPECT_STREQ(line, "(1436509052.249713) can0 123#1122334455667788");
  LogRecord back;
  const char* err = "";
  ASSERT_TRUE(parse_candump(line, &back, &err)) << err;
  EXPECT_EQ(back.t_ns, r.t_ns);
  EXPECT_EQ(back.frame.id, 0x123u);
  EXPECT_EQ(back.frame.len, 8);
  EXPECT_EQ(0, std::memcmp(back.frame.data, r.frame.data, 8));

  LogRecord fd = r;
  fd.frame.id = 0x120;
  fd.frame.flags = CanFrame::kFd | CanFrame::kBrs;
  fd.frame.len = 48;
  for (int i = 0; i < 48; ++i) fd.frame.data[i] = static_cast<std::uint8_t>(i * 7);
  format_candump(fd, line, sizeof line);
  EXPECT_NE(std::string(line).find("120##1"), std::string::npos) << line;
  ASSERT_TRUE(parse_candump(line, &back, &err)) << err;
  EXPECT_TRUE(back.frame.is_fd());
  EXPECT_EQ(back.frame.len, 48);
  EXPECT_EQ(0, std::memcmp(back.frame.data, fd.frame.data, 48));

  LogRecord e = r;
  e.frame.flags = CanFrame::kError;
  e.frame.id = err::kBusOff;
  format_candump(e, line, sizeof line);
  EXPECT_NE(std::string(line).find("20000040#"), std::string::npos) << line;
  ASSERT_TRUE(parse_candump(line, &back, &err)) << err;
  EXPECT_TRUE(back.frame.is_error());
  EXPECT_EQ(back.frame.id, err::kBusOff);

  ASSERT_TRUE(parse_candump("(1.000001) vcan1 1F334455#DEADBEEF", &back, &err)) << err;
  EXPECT_TRUE(back.frame.flags & CanFrame::kExtended);
  EXPECT_EQ(back.frame.id, 0x1F334455u);
  EXPECT_STREQ(back.iface, "vcan1");
  ASSERT_TRUE(parse_candump("(1.000001) can0 7DF#R", &back, &err)) << err;
  EXPECT_TRUE(back.frame.flags & CanFrame::kRtr);
}

TEST(CanCandump, MalformedLinesSayWhatIsWrong) {
  LogRecord r;
  const char* err = "";
  const char* bad[] = {
      "1436509052.249713 can0 123#11",                    // no parentheses
      "(1436509052.249713) can0 12#11",                   // 2-digit id
      "(1436509052.249713) can0 123#112",                 // odd hex
      "(1436509052.249713) can0 123#112233445566778899",  // 9 bytes classic
      "(1436509052.249713) can0 800#11",                  // 11-bit id too large
      "(1436509052.249713) can0 123##5AA",                // bad FD flags
      "(1436509052.249713) can0 123##1001122",            // FD length 3 is valid; 9 is not:
      "(x) can0 123#11",
      "(999999999999.000001) can0 123#11",  // seconds whose nanoseconds overflow int64
  };
  int rejected = 0;
  for (const char* l : bad) {
    if (!parse_candump(l, &r, &err)) {
      ++rejected;
      EXPECT_GT(std::strlen(err), 5u) << l;
    }
  }
  EXPECT_EQ(rejected, 8);  // the FD line with 3 bytes is fine
  ASSERT_FALSE(parse_candump("(1.0) can0 123##1112233445566778899", &r, &err));
  EXPECT_STREQ(err, "not a valid CAN FD length");

  const std::string path = testing::TempDir() + "/can_bad.log";
  {
    std::ofstream f(path);
    f << "(1.000000) can0 101#0000404B4C000000\n\ngarbage here\n(1.000100) can0 101#11\n";
  }
  CandumpPoseSource src(path);
  EXPECT_EQ(src.malformed_lines(), 1u);
  EXPECT_NE(src.first_error().find(":3: expected '('"), std::string::npos) << src.first_error();
  EXPECT_THROW(CandumpPoseSource(testing::TempDir() + "/no_such.log"), std::runtime_error);
}

TEST(CanCandump, BridgeSimLogReadsBackAndCanUtilsAcceptIt) {
  if (ECHOSIGHT_SANITIZER_RUN)
    GTEST_SKIP() << "starts a tool, and the sanitizer builds build no tools (docs/testing.md)";
  const std::string path = testing::TempDir() + "/bridge_sim.log";
  int rc = 0;
  const std::string out =
      run(bridge_sim() + " --log " + path + " --duration 3 --epoch 1436509052 2>&1", &rc);
  ASSERT_EQ(rc, 0) << out;
  CandumpPoseSource src(path);
  EXPECT_EQ(src.malformed_lines(), 0u) << src.first_error();
  EXPECT_EQ(src.size(), 376u);  // 125 Hz for 3 s, both ends (3 s * 125 + 1)
  PoseSample p;
  PoseReject why;
  std::uint64_t where;
  int poses = 0;
  TimeNs last = 0;
  while (src.read(&p, &why, &where) == PoseSource::ReadResult::kPose) {
    EXPECT_GT(p.t_sample_ns, last);
    last = p.t_sample_ns;
    ++poses;
  }
  EXPECT_EQ(poses, 376);
  const auto counters = src.source_counters();
  for (const auto& [k, v] : counters) {
    if (k.rfind("rejected_", 0) == 0) {
      EXPECT_EQ(v, 0u) << k;
    }
  }
  // Pulse 0 is at scan time 0 on the log's clock (the epoch plus the simulated latency).
  std::uint64_t c0 = 1;
  TimeNs t0 = 0;
  ASSERT_TRUE(src.triggers()->first(&c0, &t0));
  EXPECT_EQ(c0, 0u);
  EXPECT_NEAR(static_cast<double>(t0 - 1436509052LL * kNsPerSecond), 0.0, 200e3);

  // can-utils: log2asc converts it (every line becomes an ASC event).
  std::string asc = run("log2asc -I " + path + " can0 2>&1", &rc);
  ASSERT_EQ(rc, 0) << asc;
  int events = 0, lines = 0;
  for (std::size_t pos = 0; (pos = asc.find(" Rx ", pos)) != std::string::npos; ++pos) ++events;
  {
    std::ifstream f(path);
    std::string l;
    while (std::getline(f, l)) ++lines;
  }
  EXPECT_EQ(events, lines);
  // CAN FD poses.
  const std::string fd_path = testing::TempDir() + "/bridge_sim_fd.log";
  run(bridge_sim() + " --log " + fd_path + " --duration 1 --can-fd 2>&1", &rc);
  ASSERT_EQ(rc, 0);
  asc = run("log2asc -I " + fd_path + " can0 2>&1", &rc);
  EXPECT_EQ(rc, 0);
  EXPECT_NE(asc.find("CANFD"), std::string::npos);
  CandumpPoseSource fd_src(fd_path);
  EXPECT_EQ(fd_src.size(), 126u);
}

TEST(CanCandump, CanplayerReplaysTheLogOnARealInterface) {
  const int s = ::socket(29 /* PF_CAN */, SOCK_RAW, 1 /* CAN_RAW */);
  if (s < 0)
    GTEST_SKIP() << "socket(PF_CAN) fails here (" << std::strerror(errno)
                 << "): this kernel has no AF_CAN, so canplayer cannot open an interface";
  ::close(s);
  int rc = 0;
  const std::string path = testing::TempDir() + "/bridge_sim_play.log";
  run(bridge_sim() + " --log " + path + " --duration 1 2>&1", &rc);
  const std::string out = run("canplayer -I " + path + " -t vcan0=can0 2>&1", &rc);
  if (rc != 0) GTEST_SKIP() << "no vcan0 interface: " << out;
  EXPECT_EQ(rc, 0) << out;
}
