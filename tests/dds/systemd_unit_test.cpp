// The systemd unit, sysctl drop-in and default config as shipped: `systemd-analyze verify`
// accepts the unit (pointed at this build's daemon and the repo's config, since verify checks
// that ExecStart exists), the offline security analysis stays at "OK" exposure or better, the
// default config is valid, and `cmake --install` puts every piece where the unit expects it.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <array>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <regex>

#include "tests/dds/child_process.h"

using namespace echosight::test;
namespace fs = std::filesystem;

namespace {

struct Result {
  int code = -1;
  std::string output;
};

Result sh(const std::string& cmd) {
  Result r;
  FILE* p = popen((cmd + " 2>&1").c_str(), "r");
  if (!p) return r;
  std::array<char, 4096> buf;
  while (std::size_t n = fread(buf.data(), 1, buf.size(), p)) r.output.append(buf.data(), n);
  const int st = pclose(p);
  r.code = WIFEXITED(st) ? WEXITSTATUS(st) : -1;
  return r;
}

const std::string kSrc = ECHOSIGHT_SOURCE_DIR;

// The unit with ExecStart pointed at this build (verify requires the binary to exist).
std::string unit_for_this_build(const std::string& dir) {
  std::string unit = slurp(kSrc + "/systemd/echosightd.service");
  unit = std::regex_replace(unit, std::regex("/usr/bin/echosightd"), ECHOSIGHTD_PATH);
  unit = std::regex_replace(unit, std::regex("/etc/echosight/echosightd.toml"),
                            kSrc + "/systemd/echosightd.toml");
  const std::string path = dir + "/echosightd.service";
  std::ofstream(path) << unit;
  return path;
}

// The install and the package both run this build's install scripts; one at a time, since
// ctest -j runs them side by side on a many-core machine.
std::string locked(const std::string& cmd) {
  return "flock " + std::string(ECHOSIGHT_BINARY_DIR) + "/.install-test.lock " + cmd;
}

// What a failed install or package step needs next to its own output: the space left.
std::string with_disk_space(const Result& r, const std::string& dir) {
  return r.output + "\n" + sh("df -h " + dir).output;
}

}  // namespace

TEST(SystemdUnit, VerifyAcceptsTheUnit) {
  if (sh("command -v systemd-analyze").code != 0) GTEST_SKIP() << "systemd-analyze not installed";
  const std::string dir = fresh_dir("unit");
  const std::string unit = unit_for_this_build(dir);
  const Result r = sh("systemd-analyze verify --man=no " + unit);
  EXPECT_EQ(r.code, 0) << r.output;
  EXPECT_EQ(r.output.find("echosightd.service:"), std::string::npos)
      << "a complaint about the unit:\n"
      << r.output;
  // The properties the issue asks for are really in it.
  const std::string text = slurp(unit);
  for (const char* key :
       {"Type=notify", "WatchdogSec=", "Restart=on-failure", "CPUAffinity=", "CPUSchedulingPolicy=",
        "LimitRTPRIO=", "LimitMEMLOCK=", "NoNewPrivileges=yes", "ProtectSystem=strict",
        "PrivateTmp=yes",
        "CapabilityBoundingSet=CAP_NET_ADMIN CAP_NET_RAW CAP_SYS_NICE CAP_IPC_LOCK"})
    EXPECT_NE(text.find(key), std::string::npos) << key;
}

TEST(SystemdUnit, SecurityExposureStaysOk) {
  if (sh("command -v systemd-analyze").code != 0) GTEST_SKIP() << "systemd-analyze not installed";
  const std::string dir = fresh_dir("unit_sec");
  const Result r = sh("systemd-analyze security --offline=true " + unit_for_this_build(dir));
  std::smatch m;
  ASSERT_TRUE(
      std::regex_search(r.output, m, std::regex("Overall exposure level for \\S+: ([0-9.]+)")))
      << r.output;
  const double exposure = std::stod(m[1]);
  std::printf("systemd-analyze security exposure: %.1f\n", exposure);
  EXPECT_LE(exposure, 3.0) << "docs/operations.md documents 2.6 (OK)\n" << r.output;
}

TEST(SystemdUnit, DefaultConfigAndSysctlDropInAreValid) {
  const Result c =
      sh(std::string(ECHOSIGHTD_PATH) + " --check-config " + kSrc + "/systemd/echosightd.toml");
  EXPECT_EQ(c.code, 0) << c.output;
  // sysctl drop-in: key = value lines only, for the two socket-buffer maxima.
  std::ifstream f(kSrc + "/systemd/99-echosight-sockets.conf");
  std::string line;
  int keys = 0;
  while (std::getline(f, line)) {
    if (line.empty() || line[0] == '#') continue;
    std::smatch m;
    ASSERT_TRUE(std::regex_match(line, m, std::regex("(net\\.core\\.[rw]mem_max) = ([0-9]+)")))
        << line;
    EXPECT_GE(std::stol(m[2]), 8L << 20)
        << "at least Cyclone's 8 MB request (pipeline/dds/profiles/network.xml)";
    ++keys;
  }
  EXPECT_EQ(keys, 2);
}

TEST(Install, CmakeInstallPutsEveryPieceInPlace) {
  const std::string dir = fresh_dir("install");
  const Result r = sh(
      locked("env DESTDIR=" + dir + " cmake --install " + ECHOSIGHT_BINARY_DIR + " --prefix /usr"));
  ASSERT_EQ(r.code, 0) << with_disk_space(r, dir);
  for (const char* p :
       {"/usr/bin/echosightd", "/usr/bin/echosight-headset",
        "/usr/lib/systemd/system/echosightd.service", "/usr/lib/sysctl.d/99-echosight-sockets.conf",
        "/etc/echosight/echosightd.toml", "/etc/echosight/cyclonedds-network.xml",
        "/usr/share/echosight/dds-security-setup", "/usr/share/doc/echosight/operations.md"})
    EXPECT_TRUE(fs::exists(dir + p)) << p << " not installed\n" << r.output;
  // The OpenCV I/O plugin where the installed programs look for it (../<libdir>/echosight).
  const std::string plugin = "/usr/" ECHOSIGHT_PLUGIN_INSTALL_DIR "/libechosight_opencv_io.so";
  EXPECT_TRUE(fs::exists(dir + plugin)) << plugin << " not installed\n" << r.output;
  // The unit's paths are the installed ones.
  const std::string unit = slurp(dir + "/usr/lib/systemd/system/echosightd.service");
  EXPECT_NE(unit.find("ExecStart=/usr/bin/echosightd --config /etc/echosight/echosightd.toml"),
            std::string::npos);
  EXPECT_NE(unit.find("file:///etc/echosight/cyclonedds-network.xml"), std::string::npos);
  if (!HasFailure()) fs::remove_all(dir);
}

TEST(Install, CpackDebHoldsDaemonHeadsetUnitAndConfig) {
  if (sh("command -v dpkg-deb && command -v cpack").code != 0)
    GTEST_SKIP() << "dpkg-deb or cpack not installed";
  const std::string dir = fresh_dir("cpack");
  const Result r = sh("cd " + dir + " && " +
                      locked("cpack -G DEB --config " + std::string(ECHOSIGHT_BINARY_DIR) +
                             "/CPackConfig.cmake"));
  ASSERT_EQ(r.code, 0) << with_disk_space(r, dir);
  std::string deb;
  for (const auto& e : fs::directory_iterator(dir))
    if (e.path().extension() == ".deb") deb = e.path().string();
  ASSERT_FALSE(deb.empty()) << r.output;
  const Result list = sh("dpkg-deb -c " + deb);
  for (const char* p :
       {"./usr/bin/echosightd", "./usr/bin/echosight-headset",
        "./usr/lib/systemd/system/echosightd.service",
        "./usr/lib/sysctl.d/99-echosight-sockets.conf", "./etc/echosight/echosightd.toml",
        "./etc/echosight/cyclonedds-network.xml",
        "./usr/" ECHOSIGHT_PLUGIN_INSTALL_DIR "/libechosight_opencv_io.so"})
    EXPECT_NE(list.output.find(p), std::string::npos) << p << "\n" << list.output;
  const Result info = sh("dpkg-deb -I " + deb + " conffiles");
  EXPECT_NE(info.output.find("/etc/echosight/echosightd.toml"), std::string::npos) << info.output;
  // Debian policy: installed binaries are stripped (CPACK_STRIP_FILES).
  const Result bin =
      sh("dpkg-deb -x " + deb + " " + dir + "/x && readelf -S " + dir + "/x/usr/bin/echosightd");
  ASSERT_EQ(bin.code, 0) << bin.output;
  EXPECT_EQ(bin.output.find(".debug_info"), std::string::npos) << bin.output;
  if (!HasFailure()) fs::remove_all(dir);
}
