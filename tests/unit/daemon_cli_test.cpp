
// The daemon's command-line contract, run as a separate process the way users and tools do.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include "tests/unit/shell.h"
#include "tests/unit/test_scans.h"

namespace fs = std::filesystem;

namespace {

using Result = echosight::test::ShellResult;
Result sh(const std::string& cmd) { return echosight::test::run_shell(cmd); }

std::string slurp(const fs::path& p) {
  std::ifstream f(p, std::ios::binary);
  std::stringstream s;
  s << f.rdbuf();
  return s.str();
}

const std::string kDaemon = ECHOSIGHTD_PATH;

}  // namespace

TEST(DaemonCli, HelpDocumentsEveryOption) {
  const Result r = sh(kDaemon + " --help");
  EXPECT_EQ(r.code, 0);
  for (const char* opt :
       {"--config", "--out", "--check-config", "--duration", "--fast", "--seed", "fan-detect"})
    EXPECT_NE(r.output.find(opt), std::string::npos) << opt << " missing from --help";
}

TEST(DaemonCli, CheckConfigNamesTheBadKey) {
  const fs::path cfg = fs::temp_directory_path() / "es_cli_bad.toml";
  std::ofstream(cfg) << "[echo]\nbeams = 0\n[voxel]\nsiz_m = 0.001\n";
  const Result r = sh(kDaemon + " --check-config " + cfg.string());
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.output.find("echo.beams"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("voxel.siz_m: unknown key"), std::string::npos) << r.output;
  const fs::path good = fs::temp_directory_path() / "es_cli_good.toml";
  std::ofstream(good) << "[echo]\nbeams = 128\n";
  EXPECT_EQ(sh(kDaemon + " --check-config " + good.string()).code, 0);
}

TEST(DaemonCli, QuickSimulatedScanWritesCloudPcdAndSummary) {
  const fs::path dir = fs::temp_directory_path() / "es_cli_run";
  fs::remove_all(dir);
  const fs::path cfg = fs::temp_directory_path() / "es_cli_quick.toml";
  std::ofstream(cfg) << echosight::test::quick_scan_toml();
  const Result r = sh(kDaemon + " --config " + cfg.string() + " --fast -q --out " + dir.string());
  ASSERT_EQ(r.code, 0) << r.output;
  const std::string ply = slurp(dir / "cloud.ply");
  ASSERT_EQ(ply.rfind("ply\nformat binary_little_endian 1.0\n", 0), 0u);
  const auto n_pos = ply.find("element vertex ");
  ASSERT_NE(n_pos, std::string::npos);
  const long n = std::stol(ply.substr(n_pos + 15));
  const auto body = ply.find("end_header\n") + 11;
  EXPECT_GT(n, 1000);
  EXPECT_EQ(ply.size() - body, static_cast<std::size_t>(n) * 28)
      << "x y z intensity count confidence label = 28 bytes";
  EXPECT_NE(ply.find("property uint label"), std::string::npos);
  EXPECT_NE(ply.find("property float confidence"), std::string::npos);
  EXPECT_NE(ply.find("property uint count"), std::string::npos);
  const std::string pcd = slurp(dir / "cloud.pcd");
  EXPECT_NE(pcd.find("FIELDS x y z intensity count confidence label"), std::string::npos);
  EXPECT_NE(pcd.find("POINTS " + std::to_string(n)), std::string::npos);
  const std::string js = slurp(dir / "summary.json");
  for (const char* k : {"\"frames\"", "\"used\"", "\"dropped\"", "\"no_pose_in_time\"",
                        "\"voxels\"", "\"end_to_end_latency\"", "\"p99_ns\"", "\"echo_filter\""})
    EXPECT_NE(js.find(k), std::string::npos) << k;
  EXPECT_NE(js.find("\"in_flight\": 0"), std::string::npos) << "every frame accounted for";
  EXPECT_TRUE(fs::exists(dir / "truth_visible.ply"));
}

// Shell: waits (at most 60 s) until process $pid blocks SIGUSR1 (bit 10 of SigBlk), i.e. has
// reached echosightd's main; a signal before that would kill it (slow start under ASan).
const std::string kWaitUntilSignalsBlocked =
    "for i in $(seq 600); do m=$(awk '/^SigBlk/{print $2}' /proc/$pid/status 2>/dev/null); "
    "[ -n \"$m\" ] && [ $(( 0x$m & 0x200 )) -ne 0 ] && break; sleep 0.1; done; ";

// Until the stage threads run (the scan has begun: start-up is over).
const std::string kWaitUntilScanning =
    "for i in $(seq 600); do grep -qs es-grabber /proc/$pid/task/*/comm && break; sleep 0.1; "
    "done; ";

TEST(DaemonCli, SigintDrainsWritesOutputsAndExitsZero) {
  const fs::path dir = fs::temp_directory_path() / "es_cli_sigint";
  fs::remove_all(dir);
  // Real-rate default scan, interrupted 2 s into the scan.
  const Result r = sh("(" + kDaemon + " --no-realtime -q --out " + dir.string() + " & pid=$!; " +
                      kWaitUntilScanning + "sleep 2; kill -INT $pid; wait $pid; echo rc=$?)");
  EXPECT_NE(r.output.find("rc=0"), std::string::npos) << r.output;
  EXPECT_TRUE(fs::exists(dir / "cloud.ply"));
  const std::string js = slurp(dir / "summary.json");
  EXPECT_NE(js.find("\"stopped_early\": true"), std::string::npos) << js.substr(0, 400);
}

TEST(DaemonCli, Sigusr1PrintsTheStageTableWhileRunning) {
  const fs::path dir = fs::temp_directory_path() / "es_cli_usr1";
  const Result r = sh("(" + kDaemon + " --no-realtime -q --out " + dir.string() + " & pid=$!; " +
                      kWaitUntilScanning + "sleep 1; kill -USR1 $pid; sleep 1; kill -INT $pid; " +
                      "wait $pid; echo rc=$?)");
  EXPECT_NE(r.output.find("rc=0"), std::string::npos) << r.output;
  // Printed once on SIGUSR1 (and once more at exit unless -q): the header and every stage.
  EXPECT_NE(r.output.find("stage "), std::string::npos) << r.output;
  for (const char* s :
       {"grabber", "pose_reader", "synchronizer", "echo_filter", "back_projector", "voxel_hash"})
    EXPECT_NE(r.output.find(s), std::string::npos) << s;
}

TEST(DaemonCli, UnreadableSourceIsAClearErrorNotACrash) {
  const fs::path cfg = fs::temp_directory_path() / "es_cli_nofile.toml";
  std::ofstream(cfg) << "[frames]\nsource = \"mha\"\npath = "
                        "\"/nonexistent/scan.mha\"\n[poses]\nsource = \"mha\"\n";
  const Result r = sh(kDaemon + " --config " + cfg.string() + " --out " +
                      (fs::temp_directory_path() / "es_x").string());
  EXPECT_EQ(r.code, 2) << r.output;
  EXPECT_NE(r.output.find("/nonexistent/scan.mha"), std::string::npos) << r.output;
}

// Issue #27's file: a binary STL as CAD exporters write it, its 80-byte header beginning with
// "solid", 12 triangles of a 20 mm cube in millimetres (684 bytes, the binary layout's size).
// It is read as binary; unscaled, the cube is 20 m across, larger than the tank, and the daemon
// refuses it naming the key that fixes it (it used to render at a crawl and ignore SIGTERM).
TEST(DaemonCli, MillimetreStlWithASolidHeaderIsRefusedWithTheKeyThatFixesIt) {
  const fs::path dir = fs::temp_directory_path() / "es_cli_cad_stl";
  fs::remove_all(dir);
  fs::create_directories(dir);
  std::string stl = "solid part1 exported by a CAD program";
  stl.resize(80, ' ');
  const auto put = [&stl](auto v) { stl.append(reinterpret_cast<const char*>(&v), sizeof v); };
  const float c[8][3] = {{0, 0, 0},  {20, 0, 0},  {20, 20, 0},  {0, 20, 0},
                         {0, 0, 20}, {20, 0, 20}, {20, 20, 20}, {0, 20, 20}};
  const int f[12][3] = {{0, 2, 1}, {0, 3, 2}, {4, 5, 6}, {4, 6, 7}, {0, 1, 5}, {0, 5, 4},
                        {1, 2, 6}, {1, 6, 5}, {2, 3, 7}, {2, 7, 6}, {3, 0, 4}, {3, 4, 7}};
  put(std::uint32_t{12});
  for (const auto& t : f) {
    put(0.0f), put(0.0f), put(0.0f);
    for (int v : t) put(c[v][0]), put(c[v][1]), put(c[v][2]);
    put(std::uint16_t{0});
  }
  ASSERT_EQ(stl.size(), 684u);
  std::ofstream(dir / "part.stl", std::ios::binary) << stl;
  std::ofstream(dir / "unscaled.toml") << "[sim]\npreset = \"quick\"\n[sim.scene]\n"
                                          "mesh_0.path = \"part.stl\"\n";
  const Result bad = sh("timeout 60 " + kDaemon + " --config " + (dir / "unscaled.toml").string() +
                        " --fast -q --out " + (dir / "out").string());
  EXPECT_EQ(bad.code, 2) << bad.output;
  EXPECT_NE(bad.output.find("part.stl): 20 x 20 x 20 m after scale 1, larger than the 0.6 x "
                            "0.4 m tank"),
            std::string::npos)
      << bad.output;
  EXPECT_NE(bad.output.find("sim.scene.mesh_0.scale = 0.001"), std::string::npos) << bad.output;
  // Scaled to metres, the same file is a 20 mm cube on the bed and the scan runs.
  std::ofstream(dir / "scaled.toml") << "[sim]\npreset = \"quick\"\n[sim.scene]\n"
                                        "mesh_0.path = \"part.stl\"\nmesh_0.scale = 0.001\n";
  const Result good = sh("timeout 300 " + kDaemon + " --config " + (dir / "scaled.toml").string() +
                         " --fast -q --duration 0.5 --out " + (dir / "out").string());
  EXPECT_EQ(good.code, 0) << good.output;
  EXPECT_TRUE(fs::exists(dir / "out" / "cloud.ply"));
  fs::remove_all(dir);
}

// SIGTERM while the daemon is still building its scene (here procedural objects tessellated to
// a chord error of 0.1 um: millions of triangles, seconds to minutes of start-up) ends it at
// once, with the reason, instead of waiting for a scan loop that has not begun.
TEST(DaemonCli, SigtermDuringASlowStartUpEndsIt) {
  const fs::path dir = fs::temp_directory_path() / "es_cli_slow_start";
  fs::remove_all(dir);
  fs::create_directories(dir);
  std::ofstream(dir / "slow.toml") << "[sim]\npreset = \"quick\"\n[sim.scene]\n"
                                      "mesh_tolerance_m = 1e-7\n";
  const Result r =
      sh("(" + kDaemon + " --config " + (dir / "slow.toml").string() + " --no-realtime -q --out " +
         (dir / "out").string() + " & pid=$!; " + kWaitUntilSignalsBlocked + "sleep 0.5; " +
         "grep -qs es-grabber /proc/$pid/task/*/comm && echo scanning; " +
         "kill -TERM $pid; wait $pid; echo rc=$?)");
  ASSERT_EQ(r.output.find("scanning"), std::string::npos)
      << "start-up was over before the signal: the test proves nothing\n"
      << r.output;
  EXPECT_NE(r.output.find("rc=143"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("during start-up: exiting before the scan began"), std::string::npos)
      << r.output;
  EXPECT_FALSE(fs::exists(dir / "out" / "cloud.ply"));
  fs::remove_all(dir);
}
