// echosight_bench_carve: the evidence map's carving (issue #22) on one core, frame by frame on
// the beams of a real simulated scan, against OctoMap on the same rays in the same run.
// Inputs (scan_rays.h): quick_sim_config's scan at 60 frames/s through the daemon's echo filter
// and back-projector with rays enabled, as Pipeline builds them: 256 beams per frame, each a
// ray from its search start on the convex probe's face to its echo (or to the end of its search).
// Ours: per frame what VoxelHashStage::step does to the map: VoxelHash::insert_batch of the
// frame's echoes, then RayCarver::carve of its rays, into a map with the daemon's defaults
// (1 mm, 2^21 slots, [voxel.occupancy] defaults). Anchors (carve_anchors.h): OctoMap at 1 mm,
// per-ray computeRayKeys + updateNode (the faithful one: our beams each start at their own
// point), the same lazily, and insertPointCloud with one origin per frame.
// Each iteration is the whole scan into a fresh map (construction untimed); per-frame times are
// the pinned thread's CPU time (CLOCK_THREAD_CPUTIME_ID), over every iteration.
#include <benchmark/benchmark.h>
#include <time.h>

#include <algorithm>
#include <cinttypes>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <string>
#include <vector>

#include "bench/bench_common.h"
#include "bench/gbench_collect.h"
#include "bench/scan_rays.h"
#include "pipeline/config/config.h"
#include "pipeline/runtime/clock.h"
#include "pipeline/voxel/ray_carver.h"
#include "pipeline/voxel/voxel_hash.h"
#ifdef ECHOSIGHT_BENCH_HAVE_OCTOMAP
#include "bench/carve_anchors.h"
#endif

using namespace echosight;
using namespace echosight::bench;

namespace {

constexpr double kFrameBudgetMs = 1000.0 / 60.0;  // 60 frames/s

std::int64_t thread_cpu_ns() noexcept {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}

double percentile_ms(std::vector<std::int64_t> v, double q) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  const auto i = static_cast<std::size_t>(q * static_cast<double>(v.size() - 1) + 0.5);
  return static_cast<double>(v[std::min(i, v.size() - 1)]) / 1e6;
}

struct CarveSetup {
  RayScan scan;
  Config cfg;
  // Ours, over every iteration: the frame's time, and its insert_batch / carve parts.
  std::vector<std::int64_t> frame_ns, insert_ns, carve_ns;
  // Ours, last iteration.
  CarveCounts counts;
  std::uint64_t inserted = 0;  // points added or updated by insert_batch
  std::size_t voxels = 0, output_voxels = 0;
  std::uint64_t confirmed = 0, faded = 0;
};

void bm_ours(benchmark::State& state, CarveSetup* s) {
  const auto& v = s->cfg.voxel;
  std::unique_ptr<VoxelHash> hash;
  std::unique_ptr<RayCarver> carver;
  std::uint64_t updates = 0, frames = 0;
  for (auto _ : state) {
    state.PauseTiming();
    hash.reset();  // freeing and allocating the table is the daemon's start-up, not carving
    hash = std::make_unique<VoxelHash>(static_cast<std::size_t>(v.capacity), v.size_m,
                                       v.max_load_factor, v.occupancy);
    carver = std::make_unique<RayCarver>(v.occupancy, v.size_m);
    state.ResumeTiming();
    std::uint64_t inserted = 0;
    for (RayFrame& f : s->scan.frames) {
      // What VoxelHashStage::step does to the map per batch: insert, then carve.
      const std::int64_t t0 = thread_cpu_ns();
      const VoxelHash::BatchCounts c = hash->insert_batch(
          f.points.data(), static_cast<std::uint32_t>(f.points.size()), f.frame_seq);
      const std::int64_t t1 = thread_cpu_ns();
      carver->carve(hash.get(), f.rays.data(), static_cast<std::uint32_t>(f.rays.size()),
                    f.frame_seq);
      const std::int64_t t2 = thread_cpu_ns();
      s->frame_ns.push_back(t2 - t0);
      s->insert_ns.push_back(t1 - t0);
      s->carve_ns.push_back(t2 - t1);
      inserted += c.added + c.updated;
    }
    benchmark::ClobberMemory();
    s->counts = carver->totals();
    s->inserted = inserted;
    updates += s->counts.voxels_visited + inserted;
    frames += s->scan.frames.size();
  }
  s->voxels = hash->size();
  s->output_voxels = hash->output_size();
  s->confirmed = hash->confirmed();
  s->faded = hash->faded();
  state.SetItemsProcessed(static_cast<std::int64_t>(state.iterations() * s->scan.rays));
  state.counters["updates"] =
      benchmark::Counter(static_cast<double>(updates), benchmark::Counter::kIsRate);
  state.counters["frames"] =
      benchmark::Counter(static_cast<double>(frames), benchmark::Counter::kIsRate);
}

#ifdef ECHOSIGHT_BENCH_HAVE_OCTOMAP
struct AnchorRun {
  const char* name;
  OctomapCarveMode mode;
  std::vector<std::int64_t> frame_ns;  // over every iteration
  OctomapCarveCounts counts;           // per scan
  std::size_t leaves = 0;
};

void bm_octomap_carve(benchmark::State& state, CarveSetup* s, AnchorRun* a) {
  OctomapCarver carver(s->cfg.voxel.size_m, a->mode);
  std::uint64_t updates = 0, rays = 0, frames = 0;
  for (auto _ : state) {
    state.PauseTiming();
    carver.reset();  // the previous tree's destruction is not carving work
    state.ResumeTiming();
    OctomapCarveCounts c;
    for (const RayFrame& f : s->scan.frames) {
      const std::int64_t t0 = thread_cpu_ns();
      carver.frame(f, &c);
      a->frame_ns.push_back(thread_cpu_ns() - t0);
    }
    carver.finish();
    benchmark::ClobberMemory();
    if (a->mode != OctomapCarveMode::kInsertPointCloud) {
      a->counts = c;  // insertPointCloud's were counted once, untimed (main)
    }
    updates += a->counts.free_updates + a->counts.hit_updates;
    rays += a->counts.rays;
    frames += s->scan.frames.size();
  }
  a->leaves = carver.leaves();
  state.SetItemsProcessed(static_cast<std::int64_t>(rays));
  state.counters["updates"] =
      benchmark::Counter(static_cast<double>(updates), benchmark::Counter::kIsRate);
  state.counters["frames"] =
      benchmark::Counter(static_cast<double>(frames), benchmark::Counter::kIsRate);
}
#endif

void usage() {
  std::printf(
      "echosight_bench_carve: the evidence map's carving (insert_batch + RayCarver::carve per "
      "frame) on\n"
      "the rays of a simulated scan, one core, against OctoMap on the same rays in the same run.\n"
      "usage: echosight_bench_carve [options] [Google Benchmark flags]\n%s"
      "  --frames N   consecutive frames of the quick scan (default 0: all of it)\n"
      "  --fps F      the scan's frame rate (default 60)\n\n",
      common_usage());
}

}  // namespace

int main(int argc, char** argv) {
  BenchArgs args = parse_bench_args(&argc, argv);
  std::string frames_text = "0", fps_text = "60";
  take_string_options(&argc, argv, {{"frames", &frames_text}, {"fps", &fps_text}});
  if (args.help) usage();
  if (!init_google_benchmark(argc, argv, "0.5")) return 2;
  const int max_frames = std::atoi(frames_text.c_str());
  const double fps = std::atof(fps_text.c_str());
  if (max_frames < 0 || !(fps > 0)) {
    usage();
    return 2;
  }
  const int core = pin_to_one_core(args.core);

  CarveSetup s;
  const ConfigResult cr = load_config("");
  if (!cr.errors.empty()) {
    std::fprintf(stderr, "echosight_bench_carve: default config invalid: %s\n",
                 cr.errors[0].c_str());
    return 1;
  }
  s.cfg = cr.config;
  s.cfg.voxel.occupancy.enabled = true;  // carving is what is measured, whatever the default
  const TimeNs t0 = monotonic_ns();
  std::string why;
  s.scan = simulator_scan_rays(s.cfg, fps, max_frames, &why);
  if (s.scan.frames.empty()) {
    std::fprintf(stderr, "echosight_bench_carve: no scan: %s\n", why.c_str());
    return 1;
  }
  const double n_frames = static_cast<double>(s.scan.frames.size());
  std::fprintf(stderr,
               "echosight_bench_carve: %zu frames of %d beams from %s in %.1f s: %.1f rays and "
               "%.1f echoes per frame, pinned to CPU %d\n",
               s.scan.frames.size(), s.scan.beams, s.scan.origin.c_str(),
               seconds_from_ns(monotonic_ns() - t0), static_cast<double>(s.scan.rays) / n_frames,
               static_cast<double>(s.scan.points) / n_frames, core);

  benchmark::RegisterBenchmark("ours_carve", bm_ours, &s)->Unit(benchmark::kMillisecond);
#ifdef ECHOSIGHT_BENCH_HAVE_OCTOMAP
  AnchorRun anchors[] = {
      {"octomap_ray_keys", OctomapCarveMode::kRayKeys, {}, {}, 0},
      {"octomap_ray_keys_lazy", OctomapCarveMode::kRayKeysLazy, {}, {}, 0},
      {"octomap_insert_point_cloud", OctomapCarveMode::kInsertPointCloud, {}, {}, 0},
  };
  {  // insertPointCloud's keys, from its own computeUpdate, outside the timing
    OctomapCarver counter(s.cfg.voxel.size_m, OctomapCarveMode::kInsertPointCloud);
    for (const RayFrame& f : s.scan.frames) counter.count_point_cloud_frame(f, &anchors[2].counts);
  }
  for (AnchorRun& a : anchors)
    benchmark::RegisterBenchmark(a.name, bm_octomap_carve, &s, &a)->Unit(benchmark::kMillisecond);
#else
  std::fprintf(stderr, "echosight_bench_carve: built without OctoMap: no octomap anchors\n");
#endif
  CollectingReporter rep;
  benchmark::RunSpecifiedBenchmarks(&rep);
  benchmark::Shutdown();
  if (!rep.ran("ours_carve")) return 0;  // filtered out

  const double visits_per_ray =
      static_cast<double>(s.counts.voxels_visited) / static_cast<double>(s.counts.rays);
  std::fprintf(stderr,
               "echosight_bench_carve: ours: %.1f voxel visits per ray, %" PRIu64
               " misses applied, %zu voxels (%zu output, %" PRIu64 " confirmed, %" PRIu64
               " faded); frame p50 %.3f ms p99 %.3f ms (insert p50 %.3f, carve p50 %.3f)\n",
               visits_per_ray, s.counts.voxel_updates, s.voxels, s.output_voxels, s.confirmed,
               s.faded, percentile_ms(s.frame_ns, 0.5), percentile_ms(s.frame_ns, 0.99),
               percentile_ms(s.insert_ns, 0.5), percentile_ms(s.carve_ns, 0.5));

  auto num = [](double v) { return json_number(v); };
  std::vector<std::pair<std::string, std::string>> details = {
      {"frames_source", json_string(s.scan.origin)},
      {"frames", std::to_string(s.scan.frames.size())},
      {"beams", std::to_string(s.scan.beams)},
      {"rays_per_frame", num(static_cast<double>(s.scan.rays) / n_frames)},
      {"echoes_per_frame", num(static_cast<double>(s.scan.points) / n_frames)},
      {"voxel_m", num(s.cfg.voxel.size_m)},
      {"ours_voxel_visits_per_ray", num(visits_per_ray)},
      {"ours_voxel_visits", std::to_string(s.counts.voxels_visited)},
      {"ours_points_inserted", std::to_string(s.inserted)},
      {"ours_misses_applied", std::to_string(s.counts.voxel_updates)},
      {"ours_rays_clipped", std::to_string(s.counts.rays_clipped)},
      {"ours_voxels", std::to_string(s.voxels)},
      {"ours_output_voxels", std::to_string(s.output_voxels)},
      {"ours_confirmed", std::to_string(s.confirmed)},
      {"ours_faded", std::to_string(s.faded)},
      {"ours_frame_ms_p50", num(percentile_ms(s.frame_ns, 0.5))},
      {"ours_frame_ms_p99", num(percentile_ms(s.frame_ns, 0.99))},
      {"ours_insert_ms_p50", num(percentile_ms(s.insert_ns, 0.5))},
      {"ours_carve_ms_p50", num(percentile_ms(s.carve_ns, 0.5))},
      {"ours_carve_ms_p99", num(percentile_ms(s.carve_ns, 0.99))},
      {"frame_budget_ms", num(kFrameBudgetMs)},
      {"pinned_cpu", std::to_string(core)},
      {"timing",
       json_string("Google Benchmark, CPU time of the pinned thread, whole scan into a fresh map "
                   "per iteration (map construction untimed); per-frame times: "
                   "CLOCK_THREAD_CPUTIME_ID around each frame, over every iteration")},
      {"what_ours_counts",
       json_string("voxel updates = voxel traversals: every voxel a ray's DDA crosses (a "
                   "block-bit test, a hash probe where its 4x4x4 block holds voxels; where a "
                   "voxel is stored and the beam passes its points, a miss) plus every echo "
                   "inserted (a probe and a hit update); most traversals cross empty water, "
                   "which is not stored, so they cost a bit test and no write")},
  };
#ifdef ECHOSIGHT_BENCH_HAVE_OCTOMAP
  details.emplace_back(
      "what_octomap_counts",
      json_string("voxel updates = updateNode calls: free cells (computeRayKeys / computeUpdate "
                  "keys) plus occupied cells; every one descends the 16-level tree and creates "
                  "nodes where missing, since OctoMap stores free space too"));
  for (const AnchorRun& a : anchors) {
    const std::string n = a.name;
    details.emplace_back(n + "_rays", std::to_string(a.counts.rays));
    details.emplace_back(n + "_free_updates", std::to_string(a.counts.free_updates));
    details.emplace_back(n + "_hit_updates", std::to_string(a.counts.hit_updates));
    if (a.counts.rays)
      details.emplace_back(n + "_updates_per_ray",
                           num(static_cast<double>(a.counts.free_updates + a.counts.hit_updates) /
                               static_cast<double>(a.counts.rays)));
    details.emplace_back(n + "_leaves", std::to_string(a.leaves));
    details.emplace_back(n + "_frame_ms_p50", num(percentile_ms(a.frame_ns, 0.5)));
    details.emplace_back(n + "_frame_ms_p99", num(percentile_ms(a.frame_ns, 0.99)));
  }
  details.emplace_back(
      "anchors",
      json_string("octomap_ray_keys: per ray computeRayKeys(start, end) + updateNode(key, false) "
                  "per free cell + updateNode(end, true) for an echo, lazy_eval false (what "
                  "insertRay does; each beam from its own start: the faithful comparison); "
                  "octomap_ray_keys_lazy: the same, lazy_eval true, one updateInnerOccupancy at "
                  "the end of the scan (OctoMap's best case); octomap_insert_point_cloud: "
                  "insertPointCloud of the frame's echoes from one origin, the mean of the "
                  "frame's beam starts (beams without an echo left out), lazy_eval false"));
#endif

  auto anchor_values = [&](Comparison* c, auto value_of) {
#ifdef ECHOSIGHT_BENCH_HAVE_OCTOMAP
    for (const AnchorRun& a : anchors)
      if (rep.ran(a.name)) c->anchors.emplace_back(a.name, value_of(a));
#else
    (void)c;
    (void)value_of;
#endif
  };
  try {
    {
      Comparison c = make_comparison("carve_voxel_updates", "voxel updates/s", "higher",
                                     rep.counter("ours_carve", "updates"));
      c.description =
          "evidence map, one core, per frame: insert the echoes + carve the beams (ours: voxel "
          "traversals/s, see what_ours_counts) against OctoMap's updateNode calls/s on the same "
          "rays (what_octomap_counts)";
      anchor_values(&c, [&](const auto& a) { return rep.counter(a.name, "updates"); });
#ifdef ECHOSIGHT_BENCH_HAVE_OCTOMAP
      c.targets.push_back(
          {"carving >= 10x OctoMap's voxel updates per second (per-ray "
           "computeRayKeys + updateNode)",
           "octomap_ray_keys", 10});
      c.targets.push_back(
          {"carving >= 10x OctoMap's voxel updates per second (insertPointCloud, one origin)",
           "octomap_insert_point_cloud", 10});
#endif
      c.details = details;
      write_comparison(args.out_dir, c);
    }
    {
      Comparison c =
          make_comparison("carve_rays", "rays/s", "higher", rep.items_per_second("ours_carve"));
      c.description =
          "evidence map, one core: beams carved per second (with their echoes inserted), same "
          "rays for all (octomap_insert_point_cloud: the rays with an echo only)";
      anchor_values(&c, [&](const auto& a) { return rep.items_per_second(a.name); });
      c.details = details;
      write_comparison(args.out_dir, c);
    }
    {
      Comparison c = make_comparison("carve_frames", "frames/s", "higher",
                                     rep.counter("ours_carve", "frames"));
      c.description = "evidence map, one core: frames of 256 beams inserted and carved per second";
      anchor_values(&c, [&](const auto& a) { return rep.counter(a.name, "frames"); });
      c.targets.push_back({"carving keeps up with 60 frames/s of 256 beams on one core", "", 60});
      c.details = details;
      write_comparison(args.out_dir, c);
    }
    for (const double q : {0.5, 0.99}) {
      const bool p99 = q > 0.9;
      Comparison c = make_comparison(p99 ? "carve_frame_time_p99" : "carve_frame_time_p50", "ms",
                                     "lower", percentile_ms(s.frame_ns, q));
      c.description = std::string(p99 ? "99th percentile" : "median") +
                      " time per frame (insert + carve), one core, against the 16.7 ms frame "
                      "period of 60 frames/s";
      anchor_values(&c, [&](const auto& a) { return percentile_ms(a.frame_ns, q); });
      if (p99)
        c.targets.push_back({"time per frame within the 60 frames/s budget", "", kFrameBudgetMs});
      c.details = details;
      write_comparison(args.out_dir, c);
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "echosight_bench_carve: %s\n", e.what());
    return 1;
  }
  return 0;
}
