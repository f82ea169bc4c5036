// The budgeted segmentation worker: one cycle by hand (snapshot served in the test thread), the
// budget miss, the region of interest, completion of the cut-out object and its budget, and the
// worker inside echosightd with a weight file.
#include "inference/worker/segmentation_worker.h"

#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>
#include <thread>

#include "tests/completion/mvpcc_test_weights.h"
#include "tests/inference/positional_weights.h"

using namespace echosight;
using namespace echosight::seg;
namespace fs = std::filesystem;

namespace {

struct Upstream final : Stage {
  Upstream() : Stage("upstream") {}
  Step step() noexcept override { return Step::kIdle; }
};

struct RecordingSink final : SegmentationSink {
  std::vector<std::vector<std::uint8_t>> labels;
  std::vector<std::vector<std::uint64_t>> keys;
  std::vector<std::vector<float>> xyz;
  std::vector<std::vector<std::uint8_t>> completed_labels, completed_measured;
  std::vector<std::size_t> objects;
  SegmentedObject last_object;
  std::vector<CompletedObjectMsg> completions;
  std::vector<std::vector<float>> completed_xyz;
  void publish_segmentation(const SegmentationMsg& m) noexcept override {
    labels.emplace_back(m.labels, m.labels + m.count);
    keys.emplace_back(m.keys, m.keys + (m.keys ? m.count : 0));
    xyz.emplace_back(m.xyz, m.xyz + 3 * m.count);
    objects.push_back(m.object_count);
    if (m.object_count) last_object = m.objects[0];
  }
  void publish_completion(const CompletedObjectMsg& m) noexcept override {
    completions.push_back(m);
    completed_xyz.emplace_back(m.xyz, m.xyz + 3 * m.count);
    completed_labels.emplace_back(m.labels, m.labels + (m.labels ? m.count : 0));
    completed_measured.emplace_back(m.measured, m.measured + (m.measured ? m.count : 0));
  }
};

// A completer on test weights (a small network: 32 x 32 views).
std::unique_ptr<completion::ObjectCompleter> completer() {
  const completion::MvpccSpec spec{32, 8, 3, 4};
  std::string error;
  auto k =
      completion::MvpccKernel::load(completion::test_support::mvpcc_test_weights(spec), &error);
  EXPECT_TRUE(k) << error;
  return std::make_unique<completion::ObjectCompleter>(std::move(k), 2500);
}

// A 0.2 m x 0.1 m patch of points at 2 mm (one per voxel at 1 mm), z = 0.
void fill(VoxelHash* h) {
  std::mt19937 g(3);
  std::uniform_real_distribution<float> j(-3e-4f, 3e-4f);
  for (int i = 0; i < 100; ++i)
    for (int k = 0; k < 50; ++k)
      ASSERT_NE(h->insert(-0.1f + 0.002f * i + j(g), -0.05f + 0.002f * k + j(g), 0.0f, 100, 1),
                VoxelHash::Insert::kRefusedFull);
}

std::unique_ptr<PointNetKernel> kernel() {
  std::string error;
  auto k = PointNetKernel::load(test_support::positional_weights(), &error);
  EXPECT_TRUE(k) << error;
  return k;
}

// Runs one cycle by hand: the worker asks, the "hash stage" serves, the worker segments.
void one_cycle(SegmentationWorker& w, VoxelSnapshotExchange& x, const VoxelHash& h) {
  ASSERT_EQ(w.step(), Stage::Step::kWorked);  // request
  ASSERT_TRUE(x.serve(h, 1));
  ASSERT_EQ(w.step(), Stage::Step::kWorked);  // the cycle
}

// What a worker runs against in these tests: fill()'s patch in a hash, its snapshot exchange,
// an idle upstream stage and a recording sink.
struct WorkerRig {
  VoxelHash h{1 << 16, 0.001, 0.75};
  VoxelSnapshotExchange x{h.max_voxels()};
  Upstream up;
  RecordingSink sink;
  WorkerRig() { fill(&h); }
  std::unique_ptr<SegmentationWorker> worker(
      const SegmentationWorkerParams& p, std::unique_ptr<completion::ObjectCompleter> c = nullptr) {
    return std::make_unique<SegmentationWorker>(p, kernel(), &x, &up, &h, &sink, std::move(c));
  }
  void cycle(SegmentationWorker& w) { one_cycle(w, x, h); }
};

}  // namespace

TEST(SegmentationWorker, CycleLabelsEveryRegionPointAndCutsOutTheObject) {
  WorkerRig r;
  SegmentationWorkerParams p;
  p.budget_s = 60;  // no miss even on a loaded machine
  auto w = r.worker(p);
  r.cycle(*w);
  ASSERT_EQ(r.sink.labels.size(), 1u);
  ASSERT_EQ(r.sink.labels[0].size(), r.h.size());
  EXPECT_EQ(w->cycles(), 1u);
  EXPECT_EQ(w->published(), 1u);
  EXPECT_EQ(w->budget_misses(), 0u);
  // Positional weights: x > 0 is class 1, x < 0 class 2 (after centring; the patch is centred).
  std::size_t checked = 0, object = 0;
  for (std::size_t i = 0; i < r.h.size(); ++i) {
    const float xm = r.h.stored(i).mean[0];
    const std::uint8_t l = r.sink.labels[0][i];
    object += l != 0;
    if (xm > 0.01f) {
      EXPECT_EQ(l, 1) << i;
      ++checked;
    }
    if (xm < -0.01f) {
      EXPECT_EQ(l, 2) << i;
      ++checked;
    }
  }
  EXPECT_GT(checked, r.h.size() * 8 / 10);
  ASSERT_EQ(r.sink.objects[0], 1u);
  EXPECT_EQ(r.sink.last_object.points, object);
  EXPECT_NEAR(r.sink.last_object.centroid[0], 0.0f, 0.01f);
  EXPECT_NEAR(r.sink.last_object.extent[0], 0.2f, 0.01f);
  EXPECT_NEAR(r.sink.last_object.extent[1], 0.1f, 0.01f);
  // Within the same period nothing new starts; a new snapshot epoch is needed for the next.
  EXPECT_EQ(w->step(), Stage::Step::kIdle);
}

// Issue #23: every region point comes with its voxel's key (consumers label their own voxels by
// it), and a region over max_region_points is taken at an even stride over the whole map, not
// cut off at the end of the map's (scan) order.
TEST(SegmentationWorker, RegionPointsCarryTheirKeysAndALargeRegionIsStrided) {
  WorkerRig r;
  SegmentationWorkerParams p;
  p.budget_s = 60;
  p.max_region_points = 1000;  // the patch has 5000 voxels: every 5th
  auto w = r.worker(p);
  r.cycle(*w);
  ASSERT_EQ(r.sink.keys.size(), 1u);
  ASSERT_EQ(r.sink.keys[0].size(), 1000u);
  EXPECT_EQ(w->regions_truncated(), 1u);
  for (std::size_t i = 0; i < 1000; ++i) {
    const Voxel* v = r.h.lookup(r.sink.keys[0][i]);
    ASSERT_NE(v, nullptr) << i;
    EXPECT_EQ(v->mean[0], r.sink.xyz[0][3 * i]) << "the key is that of the point's voxel";
    EXPECT_EQ(v->mean[1], r.sink.xyz[0][3 * i + 1]);
  }
  // Spread over the patch: x from -0.1 to 0.1 m, not only its first rows.
  float lo = 1, hi = -1;
  for (std::size_t i = 0; i < 1000; ++i)
    lo = std::min(lo, r.sink.xyz[0][3 * i]), hi = std::max(hi, r.sink.xyz[0][3 * i]);
  EXPECT_LT(lo, -0.09f);
  EXPECT_GT(hi, 0.09f);
}

TEST(SegmentationWorker, BudgetMissIsCountedAndTheCycleSkipped) {
  WorkerRig r;
  SegmentationWorkerParams p;
  p.budget_s = 1e-9;  // no cycle fits
  p.cycle_period_s = 1e-6;
  auto w = r.worker(p);
  r.cycle(*w);
  r.cycle(*w);
  EXPECT_EQ(w->cycles(), 2u);
  EXPECT_EQ(w->budget_misses(), 2u);
  EXPECT_EQ(w->published(), 0u);
  EXPECT_TRUE(r.sink.labels.empty()) << "a missed cycle publishes nothing";
  EXPECT_GT(w->budget_used(), 1.0);
  // A cycle that overruns is slow, not stuck: the stall detector leaves the worker alone, so a
  // starved worker never gets the scan restarted by systemd's watchdog.
  EXPECT_FALSE(w->watched());
}

TEST(SegmentationWorker, RegionOfInterestAndTooSmallRegions) {
  WorkerRig r;
  SegmentationWorkerParams p;
  p.budget_s = 60;
  p.cycle_period_s = 1e-6;
  p.roi_min_m[0] = 0.0, p.roi_max_m[0] = 1;  // x >= 0 only
  p.roi_min_m[1] = -1, p.roi_max_m[1] = 1;
  p.roi_min_m[2] = -1, p.roi_max_m[2] = 1;
  auto w = r.worker(p);
  r.cycle(*w);
  std::size_t inside = 0;
  for (std::size_t i = 0; i < r.h.size(); ++i) inside += r.h.stored(i).mean[0] >= 0.0f;
  ASSERT_EQ(r.sink.labels.size(), 1u);
  EXPECT_EQ(r.sink.labels[0].size(), inside);

  SegmentationWorkerParams q = p;
  q.roi_min_m[0] = 5, q.roi_max_m[0] = 6;  // empty region
  auto w2 = r.worker(q);
  r.cycle(*w2);
  EXPECT_EQ(w2->regions_too_small(), 1u);
  EXPECT_EQ(w2->published(), 0u);
}

TEST(SegmentationWorker, FinishesWithUpstreamAndLabelsTheFinalMap) {
  WorkerRig r;
  SegmentationWorkerParams p;
  p.budget_s = 60;
  auto w = r.worker(p);
  r.up.finished.store(true);
  EXPECT_EQ(w->step(), Stage::Step::kFinished);
  w->finish();
  ASSERT_EQ(r.sink.labels.size(), 1u);
  EXPECT_EQ(r.sink.labels[0].size(), r.h.size());
}

// --- in the daemon ---------------------------------------------------------------------------

namespace {
std::string slurp(const fs::path& p) {
  std::ifstream f(p);
  std::stringstream s;
  s << f.rdbuf();
  return s.str();
}
std::uint64_t json_uint(const std::string& js, const std::string& key) {
  const auto at = js.find("\"" + key + "\": ");
  if (at == std::string::npos) return ~0ull;
  return std::stoull(js.substr(at + key.size() + 4));
}
// Runs echosightd on the quick simulated scan with the worker on; returns summary.json.
std::string run_daemon(const std::string& name, const std::string& weights, double budget_s,
                       int* rc) {
  const fs::path dir = fs::temp_directory_path() / ("es_seg_worker_" + name);
  fs::remove_all(dir);
  fs::create_directories(dir);
  std::ofstream(dir / "cfg.toml") << "[sim]\npreset = \"quick\"\n[inference]\nenabled = true\n"
                                  << "weights = \"" << weights << "\"\ncycle_period_s = 0.05\n"
                                  << "budget_s = " << budget_s << "\n";
  const std::string cmd = std::string(ECHOSIGHTD_PATH) + " --config " +
                          (dir / "cfg.toml").string() + " --fast -q --duration 4 --out " +
                          (dir / "out").string() + " > " + (dir / "log.txt").string() + " 2>&1";
  *rc = std::system(cmd.c_str());
  return slurp(dir / "out" / "summary.json") + slurp(dir / "log.txt");
}
fs::path positional_weight_file() {
  const fs::path p = fs::temp_directory_path() / "es_seg_worker_positional.esw";
  EXPECT_EQ(write_weight_file(p.string(), test_support::positional_weights()), "");
  return p;
}
}  // namespace

TEST(SegmentationWorkerDaemon, RunsInEchosightdAndCountsIntoSummary) {
  int rc = 0;
  const std::string js = run_daemon("ok", positional_weight_file().string(), 10.0, &rc);
  ASSERT_EQ(rc, 0) << js;
  ASSERT_NE(js.find("\"inference\": {"), std::string::npos) << js;
  EXPECT_GE(json_uint(js, "cycles"), 1u) << js;
  EXPECT_GE(json_uint(js, "published"), 1u) << js;
  EXPECT_EQ(json_uint(js, "budget_misses"), 0u) << js;
}

TEST(SegmentationWorkerDaemon, BudgetMissCountedInSummary) {
  int rc = 0;
  const std::string js = run_daemon("miss", positional_weight_file().string(), 0.0001, &rc);
  ASSERT_EQ(rc, 0) << js;
  EXPECT_GE(json_uint(js, "budget_misses"), 1u) << js;
  EXPECT_EQ(json_uint(js, "published"), 0u) << js;
}

TEST(SegmentationWorkerDaemon, ShippedWeightsLoad) {
  const fs::path w = fs::path(ECHOSIGHT_SOURCE_DIR) / "inference/weights/pointnet_seg_cpu.esw";
  if (!fs::exists(w)) GTEST_SKIP() << "no shipped weights at " << w;
  int rc = 0;
  const std::string js = run_daemon("shipped", w.string(), 10.0, &rc);
  ASSERT_EQ(rc, 0) << js;
  EXPECT_GE(json_uint(js, "published"), 1u) << js;
}

TEST(SegmentationWorkerDaemon, BadWeightFileRefusedWithItsName) {
  const fs::path bad = fs::temp_directory_path() / "es_seg_worker_bad.esw";
  std::ofstream(bad) << "not a weight file";
  int rc = 0;
  const std::string out = run_daemon("bad", bad.string(), 10.0, &rc);
  EXPECT_NE(rc, 0);
  EXPECT_NE(out.find("inference.weights"), std::string::npos) << out;
  EXPECT_NE(out.find(bad.string()), std::string::npos) << out;
}

// SIGHUP re-reads the config: a budget made too small while running turns later cycles into
// misses; a config with an error is reported and not applied, and the daemon runs on.
TEST(SegmentationWorkerDaemon, SighupAppliesANewBudget) {
  const fs::path dir = fs::temp_directory_path() / "es_seg_worker_sighup";
  fs::remove_all(dir);
  fs::create_directories(dir);
  const fs::path cfg = dir / "cfg.toml";
  auto write_cfg = [&](const std::string& budget_line) {
    std::ofstream(cfg) << "[sim]\npreset = \"quick\"\n[inference]\nenabled = true\n"
                       << "weights = \"" << positional_weight_file().string()
                       << "\"\ncycle_period_s = 0.05\n"
                       << budget_line << "\n";
  };
  write_cfg("budget_s = 10");
  const std::string cmd = std::string("exec ") + ECHOSIGHTD_PATH + " --config " + cfg.string() +
                          " -q --no-realtime --duration 12 --out " + (dir / "out").string() +
                          " > " + (dir / "log.txt").string() + " 2>&1";
  const pid_t pid = fork();
  ASSERT_GE(pid, 0);
  if (pid == 0) {
    execl("/bin/sh", "sh", "-c", cmd.c_str(), static_cast<char*>(nullptr));
    _exit(127);
  }
  // SIGHUP's default action ends a process: wait until echosightd has blocked it (first thing
  // in main), then give it 2 s of cycles at the first budget.
  for (int i = 0; i < 500; ++i) {
    std::ifstream st("/proc/" + std::to_string(pid) + "/status");
    std::string line;
    unsigned long long blocked = 0;
    while (std::getline(st, line))
      if (line.rfind("SigBlk:", 0) == 0) blocked = std::stoull(line.substr(7), nullptr, 16);
    if (blocked & (1ULL << (SIGHUP - 1))) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  // Cycles at the first budget before it changes (a sanitizer build starts and runs slowly).
  std::this_thread::sleep_for(std::chrono::milliseconds(ECHOSIGHT_SANITIZER_RUN ? 6000 : 2000));
  write_cfg("budget_s = 0.0001");
  ASSERT_EQ(::kill(pid, SIGHUP), 0);
  std::this_thread::sleep_for(std::chrono::milliseconds(1000));
  write_cfg("budget_s = 0.0001\nbudget_seconds = 3");  // an unknown key
  ASSERT_EQ(::kill(pid, SIGHUP), 0);
  int st = 0;
  ASSERT_EQ(waitpid(pid, &st, 0), pid);
  const std::string log = slurp(dir / "log.txt");
  const std::string js = slurp(dir / "out" / "summary.json");
  ASSERT_TRUE(WIFEXITED(st) && WEXITSTATUS(st) == 0) << log;
  EXPECT_NE(log.find("SIGHUP: " + cfg.string() + ": inference.budget_s 10 -> 0.0001 (after "),
            std::string::npos)
      << log;
  EXPECT_NE(log.find("budget_seconds"), std::string::npos) << log;
  EXPECT_NE(log.find("not applied"), std::string::npos) << log;
  EXPECT_GE(json_uint(js, "published"), 1u) << js;      // cycles before the change
  EXPECT_GE(json_uint(js, "budget_misses"), 1u) << js;  // and after it
}

TEST(SegmentationWorker, CompletesTheCutOutObjectWithinItsFrame) {
  WorkerRig r;
  SegmentationWorkerParams p;
  p.budget_s = 60;
  p.completion.budget_s = 60;
  p.cycle_period_s = 60;  // the next cycle is far off: room for the completion
  auto w = r.worker(p, completer());
  EXPECT_TRUE(w->completes());
  EXPECT_GT(w->completion_s(), 0.0) << "the warm-up gives the first expected time";
  r.cycle(*w);
  ASSERT_EQ(r.sink.completions.size(), 1u);
  const CompletedObjectMsg& c = r.sink.completions[0];
  EXPECT_EQ(c.cycle, 1u);
  EXPECT_EQ(c.id, r.sink.last_object.id);
  EXPECT_EQ(c.label, r.sink.last_object.label);
  EXPECT_EQ(c.input_points, r.sink.last_object.points);
  EXPECT_EQ(w->completions(), 1u);
  EXPECT_EQ(w->completed_points(), c.count);
  ASSERT_GT(c.count, 0u) << "test weights paint every pixel foreground or some of them";
  // Issue #23: each completed point is marked measured (one of the object's points, unchanged)
  // or inferred, and carries the part label of its nearest measured point (the positional
  // weights label x > 0 body (1), x < 0 wing (2)).
  ASSERT_EQ(r.sink.completed_measured[0].size(), c.count);
  ASSERT_EQ(r.sink.completed_labels[0].size(), c.count);
  std::size_t measured = 0, labelled = 0;
  for (std::size_t i = 0; i < c.count; ++i) {
    const std::uint8_t m = r.sink.completed_measured[0][i];
    const std::uint8_t l = r.sink.completed_labels[0][i];
    ASSERT_LE(m, 1);
    measured += m;
    labelled += l == 1 || l == 2;
  }
  EXPECT_GT(measured, 0u) << "the symmetry fusion keeps the measured points";
  EXPECT_LT(measured, c.count) << "and adds inferred ones";
  EXPECT_EQ(labelled, c.count) << "every point gets an object part's label";
  // Every completed point decodes inside the object's normalised cube: centre +- scale (the
  // scale is the object's bounding-box diagonal).
  const float half_x = 0.5f * r.sink.last_object.extent[0],
              half_y = 0.5f * r.sink.last_object.extent[1];
  const float scale = std::sqrt(4 * half_x * half_x + 4 * half_y * half_y) + 1e-6f;
  for (std::size_t i = 0; i < c.count; ++i)
    for (int a = 0; a < 3; ++a) {
      const float v = r.sink.completed_xyz[0][3 * i + static_cast<std::size_t>(a)];
      // fill()'s patch: x in [-0.1, 0.1], y in [-0.05, 0.05], z = 0.
      const float lo = a == 0   ? -0.1f
                       : a == 1 ? -0.05f
                                : 0.0f,
                  hi = a == 0   ? 0.1f
                       : a == 1 ? 0.05f
                                : 0.0f;
      EXPECT_GE(v, 0.5f * (lo + hi) - scale - 2e-3f) << i << " axis " << a;
      EXPECT_LE(v, 0.5f * (lo + hi) + scale + 2e-3f) << i << " axis " << a;
    }
}

TEST(SegmentationWorker, CompletionThatCannotFitIsSkippedAndSmallObjectsAreNotCompleted) {
  {
    // The expected time is over the completion budget: skipped, segmentation still published.
    WorkerRig r;
    SegmentationWorkerParams p;
    p.budget_s = 60;
    p.completion.budget_s = 1e-9;
    p.cycle_period_s = 60;
    auto w = r.worker(p, completer());
    r.cycle(*w);
    EXPECT_EQ(r.sink.labels.size(), 1u);
    EXPECT_TRUE(r.sink.completions.empty());
    EXPECT_EQ(w->completions_skipped(), 1u);
    EXPECT_EQ(w->completions(), 0u);
  }
  {
    // The next cycle is due before a completion could end: skipped.
    WorkerRig r;
    SegmentationWorkerParams p;
    p.budget_s = 60;
    p.completion.budget_s = 60;
    p.cycle_period_s = 1e-6;
    auto w = r.worker(p, completer());
    r.cycle(*w);
    EXPECT_EQ(r.sink.labels.size(), 1u);
    EXPECT_TRUE(r.sink.completions.empty());
    EXPECT_EQ(w->completions_skipped(), 1u);
  }
  {
    // The object is smaller than completion_min_points: not attempted, not counted.
    WorkerRig r;
    SegmentationWorkerParams p;
    p.budget_s = 60;
    p.completion.budget_s = 60;
    p.cycle_period_s = 60;
    p.completion.min_points = 1u << 20;
    auto w = r.worker(p, completer());
    r.cycle(*w);
    EXPECT_TRUE(r.sink.completions.empty());
    EXPECT_EQ(w->completions_skipped() + w->completions() + w->completion_budget_misses(), 0u);
  }
}
