// echosight_bench_voxel: binning one scan-shaped point stream into 1 mm voxels, points/s, on one
// core, by our VoxelHash and, in the same run, by the anchors:
//   std_unordered_map             std::unordered_map<uint64_t, accumulator>, the same packed key
//                                 and the same per-voxel accumulator (mean position, count,
//                                 intensity max / sum, first / last frame); reserved for the
//                                 final voxel count before the timed loop (its best case)
//   std_unordered_map_no_reserve  the same, growing as it goes (how it is usually written)
//   pcl_voxelgrid                 pcl::VoxelGrid<pcl::PointXYZI>, leaf 1 mm, filter() over the
//                                 whole cloud (if PCL was found)
//   octomap                       octomap::OcTree at 1 mm, updateNode per point without ray
//                                 casting, lazy inner-node update (if OctoMap was found)
// Every binner gets the same points in the same order; each iteration bins the whole stream.
// Allocation that the daemon does once at start-up (our fixed table, the map's reserve) is
// outside the timing; everything a binner does per point is inside.
#include <benchmark/benchmark.h>

#include <algorithm>
#include <climits>
#include <cmath>
#include <cstdio>
#include <memory>
#include <optional>
#include <string>
#include <unordered_map>
#include <vector>

#include "bench/bench_common.h"
#include "bench/gbench_collect.h"
#include "bench/scan_points.h"
#include "bench/voxel_anchors.h"
#include "pipeline/config/config.h"
#include "pipeline/runtime/clock.h"
#include "pipeline/voxel/voxel_hash.h"

using namespace echosight;
using namespace echosight::bench;

namespace {

constexpr double kVoxelM = 0.001;

struct Accumulator {  // what one of our voxels keeps, without the key
  float mean[3];
  float intensity_max;
  float intensity_sum;
  std::uint32_t count;
  std::uint32_t first_frame;
  std::uint32_t last_frame;
};

// The same key as VoxelHash::insert: floor(coordinate / voxel) in float, packed 21 bits per axis.
inline bool voxel_key(float x, float y, float z, float inv, std::uint64_t* key) noexcept {
  const float fx = std::floor(x * inv), fy = std::floor(y * inv), fz = std::floor(z * inv);
  if (!(std::fabs(fx) < 2e6f && std::fabs(fy) < 2e6f && std::fabs(fz) < 2e6f)) return false;
  return VoxelHash::pack_key(static_cast<std::int64_t>(fx), static_cast<std::int64_t>(fy),
                             static_cast<std::int64_t>(fz), key);
}

struct Setup {
  std::vector<PointXYZI> points;
  std::size_t capacity = 0;  // our table's slots
  double max_load_factor = 0.75;
  std::size_t voxels = 0;  // distinct voxels of the stream (from an untimed pass)
  // Results of the last iteration of each binner, for the sanity check.
  std::size_t ours_voxels = 0, ours_refused = 0, map_voxels = 0, map_nr_voxels = 0, pcl_voxels = 0,
              octomap_voxels = 0;
  double ours_probes_per_insert = 0;
};

void bm_ours(benchmark::State& state, Setup* s) {
  std::unique_ptr<VoxelHash> hash;
  for (auto _ : state) {
    state.PauseTiming();
    hash.reset();
    hash = std::make_unique<VoxelHash>(s->capacity, kVoxelM, s->max_load_factor);
    state.ResumeTiming();
    // As VoxelHashStage::step: insert_batch per frame's batch (256 points), count refusals.
    std::uint64_t refused = 0;
    const std::size_t n = s->points.size();
    for (std::size_t i = 0; i < n; i += 256) {
      const std::uint32_t m = static_cast<std::uint32_t>(std::min<std::size_t>(256, n - i));
      const VoxelHash::BatchCounts c = hash->insert_batch(const_cast<PointXYZI*>(&s->points[i]), m,
                                                          static_cast<std::uint32_t>(i >> 8));
      refused += c.refused_full + c.out_of_range;
    }
    benchmark::DoNotOptimize(refused);
    benchmark::ClobberMemory();
  }
  s->ours_voxels = hash->size();
  s->ours_refused = hash->refused_full() + hash->out_of_range();
  s->ours_probes_per_insert = static_cast<double>(hash->probes()) /
                              static_cast<double>(s->points.size() - hash->out_of_range());
  state.SetItemsProcessed(static_cast<std::int64_t>(state.iterations() * s->points.size()));
}

// Diagnostics of where an insert's time goes (same stream, same point count, same run):
// refill: the stream again into a table that already holds all its voxels (every insert an
// update: what creating voxels costs is the difference); hot: the stream's first kHotPoints
// points (a few frames, ~4k voxels, ~160 KB of slots) cycled to the stream's length, so the
// table's lines stay cached: the insert's arithmetic without the cache misses, a floor for
// any layout of this table.
constexpr std::size_t kHotPoints = 8192;

void insert_stream(VoxelHash* hash, const std::vector<PointXYZI>& points, std::size_t cycle) {
  const std::size_t n = points.size();
  for (std::size_t i = 0; i < n; i += 256) {
    const std::size_t at = cycle ? i % cycle : i;
    const std::uint32_t m =
        static_cast<std::uint32_t>(std::min<std::size_t>({256, n - i, (cycle ? cycle : n) - at}));
    benchmark::DoNotOptimize(hash->insert_batch(const_cast<PointXYZI*>(&points[at]), m,
                                                static_cast<std::uint32_t>(i >> 8)));
  }
}

void bm_ours_refill(benchmark::State& state, Setup* s) {
  auto hash = std::make_unique<VoxelHash>(s->capacity, kVoxelM, s->max_load_factor);
  insert_stream(hash.get(), s->points, 0);  // untimed: every voxel now exists
  for (auto _ : state) {
    insert_stream(hash.get(), s->points, 0);
    benchmark::ClobberMemory();
  }
  state.SetItemsProcessed(static_cast<std::int64_t>(state.iterations() * s->points.size()));
}

void bm_ours_hot(benchmark::State& state, Setup* s) {
  auto hash = std::make_unique<VoxelHash>(s->capacity, kVoxelM, s->max_load_factor);
  const std::size_t cycle = std::min(kHotPoints, s->points.size()) / 256 * 256;
  for (auto _ : state) {
    insert_stream(hash.get(), s->points, cycle);
    benchmark::ClobberMemory();
  }
  state.SetItemsProcessed(static_cast<std::int64_t>(state.iterations() * s->points.size()));
}

void bin_into_map(const std::vector<PointXYZI>& points,
                  std::unordered_map<std::uint64_t, Accumulator>* map) {
  const float inv = static_cast<float>(1.0 / kVoxelM);
  const std::size_t n = points.size();
  for (std::size_t i = 0; i < n; ++i) {
    const PointXYZI& p = points[i];
    std::uint64_t key;
    if (!voxel_key(p.x, p.y, p.z, inv, &key)) continue;
    const auto frame = static_cast<std::uint32_t>(i >> 8);
    auto [it, fresh] = map->try_emplace(key);
    Accumulator& a = it->second;
    if (fresh) {
      a = {{p.x, p.y, p.z}, p.intensity, p.intensity, 1, frame, frame};
    } else {
      const float c = static_cast<float>(++a.count);
      a.mean[0] += (p.x - a.mean[0]) / c;
      a.mean[1] += (p.y - a.mean[1]) / c;
      a.mean[2] += (p.z - a.mean[2]) / c;
      a.intensity_sum += p.intensity;
      if (p.intensity > a.intensity_max) a.intensity_max = p.intensity;
      a.last_frame = frame;
    }
  }
}

void bm_unordered_map(benchmark::State& state, Setup* s, bool reserve) {
  std::optional<std::unordered_map<std::uint64_t, Accumulator>> map;
  for (auto _ : state) {
    state.PauseTiming();
    map.reset();  // freeing the previous iteration's nodes is not binning work
    map.emplace();
    if (reserve) map->reserve(s->voxels);
    state.ResumeTiming();
    bin_into_map(s->points, &*map);
    benchmark::ClobberMemory();
  }
  (reserve ? s->map_voxels : s->map_nr_voxels) = map->size();
  state.SetItemsProcessed(static_cast<std::int64_t>(state.iterations() * s->points.size()));
}

void usage() {
  std::printf(
      "echosight_bench_voxel: voxel binning throughput of one scan-shaped point stream on one "
      "core:\n"
      "our VoxelHash vs std::unordered_map, PCL VoxelGrid and OctoMap, in the same run.\n"
      "usage: echosight_bench_voxel [options] [Google Benchmark flags]\n%s"
      "  --repeats N   times the pass pattern is scanned (default 2: ~2.5 million points)\n\n",
      common_usage());
}

}  // namespace

int main(int argc, char** argv) {
  BenchArgs args = parse_bench_args(&argc, argv);
  ScanStreamParams sp;
  std::string repeats_text = std::to_string(sp.repeats);
  take_string_options(&argc, argv, {{"repeats", &repeats_text}});
  sp.repeats = std::atoi(repeats_text.c_str());
  if (args.help) usage();
  if (!init_google_benchmark(argc, argv, "0.5")) return 2;
  if (sp.repeats < 1) {
    usage();
    return 2;
  }
  const int core = pin_to_one_core(args.core);
  const Config cfg = load_config("").config;

  Setup s;
  const TimeNs t0 = monotonic_ns();
  const ScanStream stream = scan_point_stream(sp);
  s.points = stream.points;
  // Distinct voxels, untimed: sizes the map's reserve and checks our table's default capacity.
  {
    std::unordered_map<std::uint64_t, Accumulator> m;
    bin_into_map(s.points, &m);
    s.voxels = m.size();
  }
  s.max_load_factor = cfg.voxel.max_load_factor;
  s.capacity = static_cast<std::size_t>(cfg.voxel.capacity);
  while (static_cast<double>(s.capacity) * s.max_load_factor < static_cast<double>(s.voxels))
    s.capacity *= 2;
  // PCL's VoxelGrid refuses (returns the input unfiltered) when the leaf count of the bounding
  // box overflows a 32-bit int.
  double leaves = 1;
  for (int a = 0; a < 3; ++a)
    leaves *= std::floor(stream.max[a] / kVoxelM) - std::floor(stream.min[a] / kVoxelM) + 1;
  std::fprintf(stderr,
               "echosight_bench_voxel: %zu points, %zu voxels of 1 mm, box %.3f x %.3f x %.3f m "
               "(%.3g leaves, PCL's limit %d), table %zu slots, made in %.1f s, pinned to CPU %d\n",
               s.points.size(), s.voxels, stream.max[0] - stream.min[0],
               stream.max[1] - stream.min[1], stream.max[2] - stream.min[2], leaves, INT_MAX,
               s.capacity, seconds_from_ns(monotonic_ns() - t0), core);

  benchmark::RegisterBenchmark("ours_voxel_hash", bm_ours, &s)

      ->Unit(benchmark::kMillisecond);
  benchmark::RegisterBenchmark("ours_voxel_hash_refill", bm_ours_refill, &s)
      ->Unit(benchmark::kMillisecond);
  benchmark::RegisterBenchmark("ours_voxel_hash_hot", bm_ours_hot, &s)
      ->Unit(benchmark::kMillisecond);
  benchmark::RegisterBenchmark("std_unordered_map", bm_unordered_map, &s, true)

      ->Unit(benchmark::kMillisecond);
  benchmark::RegisterBenchmark("std_unordered_map_no_reserve", bm_unordered_map, &s, false)

      ->Unit(benchmark::kMillisecond);
#ifdef ECHOSIGHT_BENCH_HAVE_PCL
  benchmark::RegisterBenchmark("pcl_voxelgrid", bm_pcl_voxelgrid, &s.points, kVoxelM, &s.pcl_voxels)

      ->Unit(benchmark::kMillisecond);
#else
  std::fprintf(stderr, "echosight_bench_voxel: built without PCL: no pcl_voxelgrid anchor\n");
#endif
#ifdef ECHOSIGHT_BENCH_HAVE_OCTOMAP
  benchmark::RegisterBenchmark("octomap", bm_octomap, &s.points, kVoxelM, &s.octomap_voxels)

      ->Unit(benchmark::kMillisecond);
#else
  std::fprintf(stderr, "echosight_bench_voxel: built without OctoMap: no octomap anchor\n");
#endif
  CollectingReporter rep;
  benchmark::RunSpecifiedBenchmarks(&rep);
  benchmark::Shutdown();
  if (!rep.ran("ours_voxel_hash")) return 0;  // filtered out

  std::fprintf(
      stderr,
      "echosight_bench_voxel: voxels: ours %zu (refused %zu, %.2f probes/insert), map %zu / %zu, "
      "pcl %zu, octomap %zu\n",
      s.ours_voxels, s.ours_refused, s.ours_probes_per_insert, s.map_voxels, s.map_nr_voxels,
      s.pcl_voxels, s.octomap_voxels);
  Comparison c = make_comparison("voxel_hash_inserts", "points/s", "higher",
                                 rep.items_per_second("ours_voxel_hash"));
  c.description = "binning one scan-shaped stream of points into 1 mm voxels, one core";
  for (const char* a :
       {"pcl_voxelgrid", "std_unordered_map", "std_unordered_map_no_reserve", "octomap"})
    if (rep.ran(a)) c.anchors.emplace_back(a, rep.items_per_second(a));
  if (rep.ran("pcl_voxelgrid"))
    c.targets.push_back({"voxel hash at least 10x PCL VoxelGrid", "pcl_voxelgrid", 10});
  if (rep.ran("std_unordered_map"))
    c.targets.push_back({"voxel hash at least 3x std::unordered_map", "std_unordered_map", 3});
  auto num = [](double v) { return json_number(v); };
  // ns per point of each binner that ran (the diagnostics above included).
  std::string per_point = "{";
  for (const char* b : {"ours_voxel_hash", "ours_voxel_hash_refill", "ours_voxel_hash_hot",
                        "pcl_voxelgrid", "std_unordered_map", "octomap"})
    if (rep.ran(b)) {
      if (per_point.size() > 1) per_point += ", ";
      per_point += json_string(b) + ": " + num(1e9 / rep.items_per_second(b));
    }
  per_point += "}";
  if (rep.ran("ours_voxel_hash_hot") && rep.ran("ours_voxel_hash_refill"))
    std::fprintf(stderr,
                 "echosight_bench_voxel: ns per point: ours %.1f, refill (all updates) %.1f, hot "
                 "(lines cached) %.1f\n",
                 1e9 / rep.items_per_second("ours_voxel_hash"),
                 1e9 / rep.items_per_second("ours_voxel_hash_refill"),
                 1e9 / rep.items_per_second("ours_voxel_hash_hot"));
  c.details = {
      {"points", std::to_string(s.points.size())},
      {"voxel_m", num(kVoxelM)},
      {"distinct_voxels", std::to_string(s.voxels)},
      {"box_m", "[" + num(stream.max[0] - stream.min[0]) + ", " +
                    num(stream.max[1] - stream.min[1]) + ", " + num(stream.max[2] - stream.min[2]) +
                    "]"},
      {"pcl_leaf_count", num(leaves)},
      {"ours_capacity_slots", std::to_string(s.capacity)},
      {"ours_voxels", std::to_string(s.ours_voxels)},
      {"ours_refused", std::to_string(s.ours_refused)},
      {"ours_probes_per_insert", num(s.ours_probes_per_insert)},
      {"std_unordered_map_voxels", std::to_string(s.map_voxels)},
      {"pcl_voxelgrid_voxels", std::to_string(s.pcl_voxels)},
      {"octomap_leaves", std::to_string(s.octomap_voxels)},
      {"pinned_cpu", std::to_string(core)},
      {"ns_per_point", per_point},
      {"timing",
       json_string("Google Benchmark, CPU time of the pinned thread, whole stream per iteration")},
  };
  try {
    write_comparison(args.out_dir, c);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "echosight_bench_voxel: %s\n", e.what());
    return 1;
  }
  return 0;
}
