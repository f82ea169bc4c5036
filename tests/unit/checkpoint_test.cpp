// Checkpoints of the map (issue #24 item 4): the atomic file, the checkpoint writer's three
// files and their contents, map.ply read back and restored into a map voxel for voxel, bad
// checkpoints named, a failing folder counted without stopping, the stall detector leaving an
// unwatched stage alone; and the daemon: killed with SIGKILL mid-scan it leaves a valid last
// checkpoint, from which --resume goes on.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <thread>

#include "pipeline/eval/ply_points.h"
#include "pipeline/messages/pipeline_status_msg.h"
#include "pipeline/output/atomic_file.h"
#include "pipeline/output/checkpoint_writer.h"
#include "pipeline/output/map_checkpoint.h"
#include "tests/unit/shell.h"
#include "tests/unit/test_scans.h"

using namespace echosight;
namespace fs = std::filesystem;

namespace {

struct IdleStage final : Stage {
  IdleStage() : Stage("upstream") {}
  Step step() noexcept override { return Step::kIdle; }
};

fs::path fresh_dir(const char* name) {
  const fs::path d = fs::temp_directory_path() / name;
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

std::string slurp(const fs::path& p) {
  std::ifstream f(p, std::ios::binary);
  std::stringstream s;
  s << f.rdbuf();
  return s.str();
}

// A map with output voxels, faded ones (below the threshold) and an isolated one.
void fill(VoxelHash* h) {
  for (int i = 0; i < 2000; ++i)
    (void)h->insert(0.001f * float(i % 50) + 0.0004f, 0.001f * float(i / 50) + 0.0004f, 0.01f,
                    float(i % 200), static_cast<std::uint32_t>(i % 7));
  for (int k = 0; k < 3; ++k) (void)h->apply_miss(h->lookup(h->stored(k).key), 100 + k);
}

// Runs the writer once: its request, the serve, the write.
void one_checkpoint(CheckpointWriter& w, VoxelSnapshotExchange& x, const VoxelHash& h) {
  for (int i = 0; i < 1000 && !x.pending(); ++i) (void)w.step();
  ASSERT_TRUE(x.pending());
  ASSERT_TRUE(x.serve(h, 1));
  (void)w.step();
}

}  // namespace

TEST(AtomicFile, AppearsWholeOrNotAtAllAndNamesWhatFailed) {
  const fs::path d = fresh_dir("es_atomic_file");
  AtomicFile f((d / "a.bin").string());
  ASSERT_TRUE(f.begin()) << f.error();
  ASSERT_TRUE(f.write("hello", 5));
  EXPECT_TRUE(fs::exists(d / "a.bin.tmp"));
  EXPECT_FALSE(fs::exists(d / "a.bin")) << "nothing under the name before commit";
  ASSERT_TRUE(f.commit()) << f.error();
  EXPECT_EQ(slurp(d / "a.bin"), "hello");
  EXPECT_FALSE(fs::exists(d / "a.bin.tmp"));
  // A second write replaces it whole.
  ASSERT_TRUE(f.begin() && f.write("bye", 3) && f.commit());
  EXPECT_EQ(slurp(d / "a.bin"), "bye");
  // Abandoned (a failure, or destroyed before commit): the old file stays, no .tmp left.
  {
    AtomicFile g((d / "a.bin").string());
    ASSERT_TRUE(g.begin() && g.write("partial", 7));
  }
  EXPECT_EQ(slurp(d / "a.bin"), "bye");
  EXPECT_FALSE(fs::exists(d / "a.bin.tmp"));
  AtomicFile bad("/nonexistent-dir/x.ply");
  EXPECT_FALSE(bad.begin());
  EXPECT_FALSE(bad.write("x", 1));
  EXPECT_FALSE(bad.commit());
  EXPECT_NE(std::string(bad.error()).find("/nonexistent-dir/x.ply.tmp: open: No such file"),
            std::string::npos)
      << bad.error();
}

TEST(CheckpointWriter, WritesTheWholeMapAndItsCloudAndTheMapRestoresExactly) {
  OccupancyParams occ;
  occ.threshold = 0.5f;  // the three carved voxels fall below it
  VoxelHash h(1 << 14, 0.001, 0.75, occ);
  fill(&h);
  ASSERT_EQ(h.size(), 2000u);
  const std::size_t output = h.output_size();
  ASSERT_LT(output, h.size());
  VoxelSnapshotExchange x(h.max_voxels(), true, 1);
  IdleStage up;
  const fs::path d = fresh_dir("es_checkpoint_writer");
  CheckpointWriter w(d.string(), 1e-6, &x, &h, &up, ClusterCue{});
  EXPECT_FALSE(w.watched());
  one_checkpoint(w, x, h);
  ASSERT_EQ(w.written(), 1u) << w.error();
  EXPECT_EQ(w.failed(), 0u);
  EXPECT_EQ(w.last_voxels(), output);
  // cloud.ply: the output voxels, as the final cloud.ply lays them out.
  const std::vector<TruthPoint> cloud = read_ply_points((d / "cloud.ply").string());
  EXPECT_EQ(cloud.size(), output);
  EXPECT_NE(slurp(d / "cloud.pcd").find("POINTS " + std::to_string(output)), std::string::npos);
  // map.ply: every stored voxel, all its state.
  const MapCheckpoint m = read_map_checkpoint((d / "map.ply").string());
  EXPECT_DOUBLE_EQ(m.voxel_size_m, 0.001);
  ASSERT_EQ(m.voxels.size(), h.size());
  EXPECT_EQ(m.last_frame, 6u);
  VoxelHash back(1 << 14, 0.001, 0.75, occ);
  for (const Voxel& v : m.voxels) ASSERT_TRUE(back.restore(v));
  EXPECT_FALSE(back.restore(m.voxels[0])) << "a repeated key is refused";
  ASSERT_EQ(back.size(), h.size());
  EXPECT_EQ(back.output_size(), output);
  for (std::size_t i = 0; i < h.size(); ++i) {
    const Voxel& a = h.stored(i);
    const Voxel& b = back.stored(i);
    ASSERT_EQ(a.key, b.key) << i;
    EXPECT_EQ(std::memcmp(&a, &b, sizeof(Voxel)), 0) << "voxel " << i << " differs";
  }
  // The restored map goes on as the original would: the same point lands in the same voxel.
  const Voxel* found = back.find(h.stored(7).mean[0], h.stored(7).mean[1], h.stored(7).mean[2]);
  ASSERT_NE(found, nullptr);
  EXPECT_EQ(found->key, h.stored(7).key);
  // A second checkpoint replaces the files; no temporary is left.
  one_checkpoint(w, x, h);
  EXPECT_EQ(w.written(), 2u);
  for (const auto& e : fs::directory_iterator(d))
    EXPECT_NE(e.path().extension(), ".tmp") << e.path();
}

TEST(CheckpointWriter, AFailingFolderIsCountedAndNamedAndTheNextTryAgain) {
  VoxelHash h(1 << 12, 0.001, 0.75);
  fill(&h);
  VoxelSnapshotExchange x(h.max_voxels(), true, 1);
  IdleStage up;
  CheckpointWriter w("/nonexistent-dir", 1e-6, &x, &h, &up, ClusterCue{});
  one_checkpoint(w, x, h);
  EXPECT_EQ(w.written(), 0u);
  EXPECT_EQ(w.failed(), 1u);
  EXPECT_NE(std::string(w.error()).find("/nonexistent-dir/map.ply.tmp: open"), std::string::npos)
      << w.error();
  one_checkpoint(w, x, h);
  EXPECT_EQ(w.failed(), 2u);
  EXPECT_EQ(w.counters().drops(0), 2u);
  up.finished.store(true);
  EXPECT_EQ(w.step(), Stage::Step::kFinished) << "it ends with the voxel hash stage";
}

TEST(MapCheckpoint, BadFilesAreRefusedWithThePlaceAndReason) {
  const fs::path d = fresh_dir("es_map_checkpoint_bad");
  VoxelHash h(1 << 12, 0.001, 0.75);
  fill(&h);
  VoxelSnapshotExchange x(h.max_voxels(), true, 1);
  IdleStage up;
  CheckpointWriter w(d.string(), 1e-6, &x, &h, &up, ClusterCue{});
  one_checkpoint(w, x, h);
  const std::string good = slurp(d / "map.ply");
  auto refused = [&](const std::string& bytes, const char* what) {
    const fs::path p = d / "bad.ply";
    std::ofstream(p, std::ios::binary) << bytes;
    try {
      (void)read_map_checkpoint(p.string());
      ADD_FAILURE() << "accepted: " << what;
    } catch (const std::runtime_error& e) {
      EXPECT_NE(std::string(e.what()).find(what), std::string::npos) << e.what();
      EXPECT_NE(std::string(e.what()).find(p.string()), std::string::npos) << e.what();
    }
  };
  refused(good.substr(0, good.size() - 30), "truncated at vertex 1999 of 2000");
  refused(slurp(d / "cloud.ply"), "another vertex layout");
  refused("not a ply at all\n", "not a binary little-endian PLY");
  std::string no_size = good;
  no_size.replace(no_size.find("comment voxel_size_m"), 20, "comment voxel_sizeXm");
  refused(no_size, "voxel_size_m");
  std::string nan = good;
  const std::size_t body = nan.find("end_header\n") + 11;
  const float q = std::numeric_limits<float>::quiet_NaN();
  std::memcpy(&nan[body + 12], &q, 4);  // vertex 0's x
  refused(nan, "vertex 0: non-finite value");
  EXPECT_THROW(read_map_checkpoint("/nonexistent/map.ply"), std::runtime_error);
}

TEST(StallDetector, LeavesAnUnwatchedStageAlone) {
  PipelineStatusMsg m;
  m.stage_count = 2;
  m.stages[0] = {"checkpoint", 0, 0, 0, 0, 0, 0, 1, false, false};
  m.stages[1] = {"echo_filter", 0, 0, 0, 0, 0, 0, 100, false, true};
  EXPECT_EQ(m.stalled(1000, 10), &m.stages[1]) << "stuck 900 ns, watched";
  m.stages[1].last_step_ns = 995;
  EXPECT_EQ(m.stalled(1000, 10), nullptr) << "the checkpoint writer, stuck longer, is not watched";
}

// The daemon: SIGKILL in the middle of a real-rate scan leaves the last checkpoint whole
// (cloud.ply, cloud.pcd, map.ply readable), and --resume goes on from it.
TEST(CheckpointDaemon, SigkillLeavesAValidCheckpointAndResumeGoesOn) {
  const fs::path d = fresh_dir("es_checkpoint_daemon");
  const fs::path cfg = d / "c.toml";
  std::ofstream(cfg) << test::quick_scan_toml() << "[output]\ncheckpoint_s = 0.5\n"
                     << "[inference]\nenabled = false\n";
  const std::string daemon = ECHOSIGHTD_PATH;
  const std::string out = (d / "killed").string();
  // Until the first checkpoint is there and 1.5 s (three periods) more, then SIGKILL: no chance
  // to write anything at exit.
  const auto r =
      test::run_shell("(" + daemon + " --config " + cfg.string() + " --no-realtime -q --out " +
                      out + " & pid=$!; for i in $(seq 600); do [ -s " + out +
                      "/map.ply ] && break; sleep 0.1; done; sleep 1.5; kill -9 $pid; wait $pid; "
                      "echo rc=$?)");
  ASSERT_NE(r.output.find("rc=137"), std::string::npos) << r.output;
  EXPECT_FALSE(fs::exists(fs::path(out) / "summary.json")) << "killed: no exit-time files";
  const std::vector<TruthPoint> cloud = read_ply_points(out + "/cloud.ply");
  EXPECT_GT(cloud.size(), 100u);
  EXPECT_NE(slurp(fs::path(out) / "cloud.pcd").find("DATA binary"), std::string::npos);
  const MapCheckpoint m = read_map_checkpoint(out + "/map.ply");
  EXPECT_GE(m.voxels.size(), cloud.size());
  // --resume: the checkpoint's voxels are in the new run's map from its start.
  const std::string out2 = (d / "resumed").string();
  const auto r2 = test::run_shell(daemon + " --config " + cfg.string() + " --fast -q --resume " +
                                  out + " --out " + out2);
  ASSERT_EQ(r2.code, 0) << r2.output;
  EXPECT_NE(r2.output.find("--resume: " + std::to_string(m.voxels.size()) + " voxels of"),
            std::string::npos)
      << r2.output;
  const std::string js = slurp(fs::path(out2) / "summary.json");
  EXPECT_NE(js.find("\"resumed\": {\"from\": \"" + out +
                    "/map.ply\", \"voxels\": " + std::to_string(m.voxels.size())),
            std::string::npos)
      << js.substr(0, 600);
  const MapCheckpoint after = read_map_checkpoint(out2 + "/map.ply");
  EXPECT_GE(after.voxels.size(), m.voxels.size());
  // A checkpoint of another grid is refused with both sizes named.
  std::ofstream(d / "c2.toml") << test::quick_scan_toml() << "[voxel]\nsize_m = 0.002\n";
  const auto r3 = test::run_shell(daemon + " --config " + (d / "c2.toml").string() +
                                  " --fast -q --resume " + out + " --out " + (d / "x").string());
  EXPECT_EQ(r3.code, 2) << r3.output;
  EXPECT_NE(r3.output.find("voxel size 0.001"), std::string::npos) << r3.output;
}
