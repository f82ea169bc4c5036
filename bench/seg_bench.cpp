// echosight_bench_seg: PointNet segmentation kernel latency against libtorch on the same weights
// (same machine, same run; libtorch eval mode, no grad, batch 1, at 1 and 2 threads; its BLAS is
// the system libblas.so.3, OpenBLAS here), and farthest point sampling of 1024 of 50 000 points
// (bucketed against the plain O(n k) loop), and the segmentation worker's cycle. Median of
// repeated runs, wall clock.
#if defined(__x86_64__)
#include <immintrin.h>
#endif
#include <time.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <functional>
#include <random>
#include <string>
#include <vector>

#include "bench/bench_common.h"
#include "bench/torch_anchor.h"
#include "inference/dataset/procedural_shapes.h"
#include "inference/dataset/scene.h"
#include "inference/fps.h"
#include "inference/kernel/pointnet_kernel.h"
#include "inference/seg_classes.h"
#include "inference/training/pointnet_torch.h"
#include "inference/weights_file.h"
#include "inference/worker/segmentation_worker.h"
#include "pipeline/voxel/voxel_hash.h"
#include "pipeline/voxel/voxel_snapshot.h"

using namespace echosight;
using namespace echosight::bench;
using namespace echosight::seg;

namespace {
volatile float benchmark_sink = 0;  // keeps the FMA peak loop's result alive
double g_fma_peak_gmacs = 0;        // measured once in main

double clock_ms(clockid_t clock) {
  timespec ts{};
  clock_gettime(clock, &ts);
  return 1e3 * static_cast<double>(ts.tv_sec) + 1e-6 * static_cast<double>(ts.tv_nsec);
}

// Median over reps calls of f (after one warm-up) of the wall time, and in *process_cpu_ms (when
// given) the median CPU time of the whole process per call: above the wall time when more than
// one core worked on a call.
template <typename F>
double median_ms(int reps, F&& f, double* process_cpu_ms = nullptr) {
  std::vector<double> t, cpu;
  f();  // warm-up
  for (int i = 0; i < reps; ++i) {
    const double c0 = clock_ms(CLOCK_PROCESS_CPUTIME_ID);
    const auto a = std::chrono::steady_clock::now();
    f();
    t.push_back(
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - a).count());
    cpu.push_back(clock_ms(CLOCK_PROCESS_CPUTIME_ID) - c0);
  }
  std::nth_element(t.begin(), t.begin() + static_cast<long>(t.size() / 2), t.end());
  std::nth_element(cpu.begin(), cpu.begin() + static_cast<long>(cpu.size() / 2), cpu.end());
  if (process_cpu_ms) *process_cpu_ms = cpu[cpu.size() / 2];
  return t[t.size() / 2];
}

// The core's FMA peak in G multiply-adds/s: 12 independent chains of 8-float FMAs (enough
// to cover the latency of both FMA pipes), best of three 0.1 s runs. 0 without AVX2 + FMA.
// Reported beside the kernel's figures: the dense kernel runs near it, so what it saves is
// arithmetic, not instruction scheduling.
#if defined(__x86_64__)
__attribute__((target("avx2,fma"))) double fma_peak_gmacs_avx2() {
  double best = 0;
  for (int run = 0; run < 3; ++run) {
    __m256 acc[12];
    volatile float seed = 1.0f;
    const __m256 m = _mm256_set1_ps(seed * 0.999999f), a = _mm256_set1_ps(seed * 1e-7f);
    for (__m256& v : acc) v = _mm256_set1_ps(seed);
    constexpr long kSteps = 20'000'000;
    const auto t0 = std::chrono::steady_clock::now();
    for (long i = 0; i < kSteps; ++i) {
#pragma GCC unroll 12
      for (__m256& v : acc) v = _mm256_fmadd_ps(v, m, a);
    }
    const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    float sink[8];
    __m256 sum = acc[0];
    for (int i = 1; i < 12; ++i) sum = _mm256_add_ps(sum, acc[i]);
    _mm256_storeu_ps(sink, sum);
    benchmark_sink = sink[0];
    best = std::max(best, 12.0 * 8.0 * double(kSteps) / s / 1e9);
  }
  return best;
}

double fma_peak_gmacs() {
  return __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma") ? fma_peak_gmacs_avx2()
                                                                         : 0.0;
}
#else
double fma_peak_gmacs() { return 0.0; }
#endif

// Medians over reps rounds of each f's wall time (and process CPU time in cpu_ms), the fs
// taking turns within a round (after one warm-up call each): on a shared host a slow phase
// then slows every contender of the round alike, so their ratios hold better than when each
// is timed in its own block.
std::vector<double> interleaved_medians_ms(int reps, const std::vector<std::function<void()>>& fs,
                                           std::vector<double>* cpu_ms) {
  std::vector<std::vector<double>> t(fs.size()), cpu(fs.size());
  for (const auto& f : fs) f();
  // The order rotates from round to round, so each f follows each other one (whose cache
  // footprint it then meets) equally often.
  for (int r = 0; r < reps; ++r)
    for (std::size_t turn = 0; turn < fs.size(); ++turn) {
      const std::size_t i = (turn + static_cast<std::size_t>(r)) % fs.size();
      const double c0 = clock_ms(CLOCK_PROCESS_CPUTIME_ID);
      const auto a = std::chrono::steady_clock::now();
      fs[i]();
      t[i].push_back(
          std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - a).count());
      cpu[i].push_back(clock_ms(CLOCK_PROCESS_CPUTIME_ID) - c0);
    }
  const auto median = [](std::vector<double> v) {
    std::nth_element(v.begin(), v.begin() + static_cast<long>(v.size() / 2), v.end());
    return v[v.size() / 2];
  };
  std::vector<double> out;
  cpu_ms->clear();
  for (std::size_t i = 0; i < fs.size(); ++i) {
    out.push_back(median(t[i]));
    cpu_ms->push_back(median(cpu[i]));
  }
  return out;
}

// One comparison: our kernel on `model`'s weights and the cloud pts (kPoints x 3) against
// libtorch's forward of the same, named pointnet_kernel_latency_<name>.
void bench_kernel_against_torch(const BenchArgs& args, const std::string& name,
                                const std::string& what, const PointNetSpec& spec,
                                PointNetSeg& model, torch::Tensor pts, int reps) {
  model->eval();
  std::string error;
  auto kernel = PointNetKernel::load(model->export_weights(), &error);
  if (!kernel) {
    std::fprintf(stderr, "echosight_bench_seg: %s\n", error.c_str());
    std::exit(1);
  }
  // The same kernel multiplying every depth: what the zero-skipping GEMM saves.
  auto dense = PointNetKernel::load(model->export_weights(), &error);
  dense->set_skip_zeros(false);
  std::vector<float> logits(PointNetKernel::kPoints * std::size_t(spec.classes));
  torch::NoGradGuard ng;
  const torch::Tensor x = pts.t().unsqueeze(0).contiguous();
  double torch_ms[2], torch_cpu_ms[2];
  bool openblas_threads = set_torch_threads(1);
  // The target's pair (and the dense kernel) in turns, then the rest each in its own block.
  std::vector<double> cpu_ms;
  const std::vector<double> turns = interleaved_medians_ms(
      reps,
      {[&] { kernel->run(pts.data_ptr<float>(), logits.data()); },
       [&] { dense->run(pts.data_ptr<float>(), logits.data()); }, [&] { model->forward(x); }},
      &cpu_ms);
  const double ours = turns[0], dense_ms = turns[1], ours_cpu_ms = cpu_ms[0];
  torch_ms[0] = turns[2];
  torch_cpu_ms[0] = cpu_ms[2];
  openblas_threads = set_torch_threads(2);
  torch_ms[1] = median_ms(
      reps, [&] { model->forward(x); }, &torch_cpu_ms[1]);
  // The same kernel on Eigen's GEMM (what it ran before the AVX2 micro-kernel, and what a CPU
  // without AVX2 + FMA gets).
  auto portable = PointNetKernel::load(model->export_weights(), &error, PackedGemm::Isa::kPortable);
  const double portable_ms =
      median_ms(reps, [&] { portable->run(pts.data_ptr<float>(), logits.data()); });
  Comparison c = make_comparison("pointnet_kernel_latency_" + name, "ms", "lower", ours);
  c.anchors = {{"libtorch_1_thread", torch_ms[0]},
               {"libtorch_2_threads", torch_ms[1]},
               {"kernel_without_zero_skipping", dense_ms},
               {"kernel_eigen_gemm", portable_ms}};
  c.description = "PointNet segmentation of one 1024-point cloud, " + what +
                  ": our kernel (1 thread; AVX2 + FMA GEMM with zero-skipping where the CPU has "
                  "it) vs libtorch forward (eval, no grad, batch 1) on the same weights, and vs "
                  "the same kernel multiplying every depth and on Eigen's GEMM";
  c.targets = {{"kernel at most 0.25x libtorch's single-thread latency", "libtorch_1_thread", 4.0}};
  c.details = {{"architecture", json_string(spec.architecture())},
               {"repetitions", json_number(reps)},
               {"timing", json_string("ours, kernel_without_zero_skipping and libtorch_1_thread "
                                      "timed in turns within each repetition")},
               {"core_fma_peak_g_multiply_adds_per_s", json_number(g_fma_peak_gmacs)},
               {"avx2_fma", kernel->uses_avx2() ? "true" : "false"},
               {"openblas_threads_set", openblas_threads ? "true" : "false"},
               {"kernel_process_cpu_ms", json_number(ours_cpu_ms)},
               {"libtorch_1_thread_process_cpu_ms", json_number(torch_cpu_ms[0])},
               {"libtorch_2_threads_process_cpu_ms", json_number(torch_cpu_ms[1])}};
  write_comparison(args.out_dir, c);
}

// preset: "cpu" (shipped), "paper", or "cpu_skip0" (the cpu widths without skip layers, the
// shipped architecture until 2026-12-18): random weights (torch's initialisation, seed 1) on
// a Gaussian cloud scaled into the unit sphere.
void bench_network(const BenchArgs& args, const std::string& preset, int reps) {
  PointNetSpec spec =
      preset == "paper" ? PointNetSpec::paper(kSegClassCount) : PointNetSpec::cpu(kSegClassCount);
  if (preset == "cpu_skip0") spec.skip = 0;
  torch::manual_seed(1);
  PointNetSeg model(spec);
  torch::Tensor pts = torch::randn({PointNetKernel::kPoints, 3});
  pts = pts / pts.norm(2, 1).max();
  bench_kernel_against_torch(args, preset, preset + " widths, random weights, Gaussian cloud", spec,
                             model, pts, reps);
}

// The shipped model (a weight file) on what it is trained for: a procedural airplane scene in
// the one-side variant (seabed, rocks, noise), sampled and normalised as the dataset's clouds.
// Zero-skipping's gain depends on the activations, so this is the figure that speaks for the
// worker.
void bench_shipped(const BenchArgs& args, const std::string& weights_path, int reps) {
  const WeightLoad w = read_weight_file(weights_path);
  std::string error;
  const std::optional<PointNetSpec> spec =
      w.error.empty() ? PointNetSpec::parse(w.file.architecture, &error) : std::nullopt;
  if (!spec) {
    std::fprintf(stderr, "echosight_bench_seg: %s\n",
                 w.error.empty() ? error.c_str() : w.error.c_str());
    std::exit(1);
  }
  PointNetSeg model(*spec);
  error = model->import_weights(w.file);
  if (!error.empty()) {
    std::fprintf(stderr, "echosight_bench_seg: %s: %s\n", weights_path.c_str(), error.c_str());
    std::exit(1);
  }
  DatasetRng rng(1);
  const LabelledMesh plane = random_airplane(rng, 0.004f);
  const LabelledCloud scene = make_scene(plane, SceneVariant::kOneSide, rng);
  SampledCloud cloud;
  if (!sample_cloud(scene, PointNetKernel::kPoints, rng, &cloud)) {
    std::fprintf(stderr, "echosight_bench_seg: the bench scene has too few points\n");
    std::exit(1);
  }
  torch::Tensor pts = torch::from_blob(cloud.xyz.data(), {PointNetKernel::kPoints, 3}).clone();
  bench_kernel_against_torch(
      args, "shipped",
      "the shipped weights (" + weights_path + ") on a procedural airplane scene, one-side variant",
      *spec, model, pts, reps);
}

void bench_fps(const BenchArgs& args, int reps) {
  const std::size_t n = 50000, k = 1024;
  std::mt19937 g(1);
  std::uniform_real_distribution<float> u(-1, 1);
  std::vector<float> xyz(3 * n);
  for (auto& v : xyz) v = u(g);
  std::vector<std::uint32_t> picks(k);
  FarthestPointSampler fps(n);
  const double ours = median_ms(reps, [&] { (void)fps.sample(xyz.data(), n, k, 0, picks.data()); });
  const double plain = median_ms(std::max(3, reps / 5), [&] {
    farthest_point_sample_plain(xyz.data(), n, k, 0, picks.data());
  });
  Comparison c = make_comparison("fps_1024_of_50k", "ms", "lower", ours);
  c.anchors = {{"plain_fps", plain}};
  c.description =
      "farthest point sampling, 1024 of 50 000 uniform points in a cube: bucketed "
      "sampler (same picks) vs the plain O(n k) loop, both ours, 1 thread";
  write_comparison(args.out_dir, c);
}
// The worker's cycle on a region of n voxels (a 0.3 m x 0.3 m seabed patch with a bump, 1 mm
// voxels): crop + FPS + kernel + labels carried back + cut-out, timed by the worker itself
// (its service histogram), against libtorch's single-thread forward of one 1024-point cloud on
// the same weights (the network alone, without sampling or carrying labels back). The kernel
// runs with the worker's default 4 test-time rotations ([inference] rotations).
void bench_worker(const BenchArgs& args, std::size_t n, int reps) {
  constexpr int kRotations = 4;
  const PointNetSpec spec = PointNetSpec::cpu(kSegClassCount);
  torch::manual_seed(1);
  PointNetSeg model(spec);
  model->eval();
  std::string error;
  auto kernel = PointNetKernel::load(model->export_weights(), &error);
  if (!kernel) {
    std::fprintf(stderr, "echosight_bench_seg: %s\n", error.c_str());
    std::exit(1);
  }
  kernel->set_rotations(kRotations);
  VoxelHash hash(std::size_t(1) << 20, 0.001, 0.75);
  std::mt19937 g(2);
  std::uniform_real_distribution<float> u(-0.15f, 0.15f);
  while (hash.size() < n) {
    const float x = u(g), y = u(g);
    const float z = 0.04f * std::exp(-(x * x + y * y) / 0.004f);
    (void)hash.insert(x, y, z, 100, 1);
  }
  VoxelSnapshotExchange exchange(hash.max_voxels());
  struct Upstream final : Stage {
    Upstream() : Stage("upstream") {}
    Step step() noexcept override { return Step::kIdle; }
  } up;
  SegmentationWorkerParams p;
  p.cycle_period_s = 1e-6;
  p.budget_s = 3600;
  p.max_region_points = n;
  SegmentationWorker worker(p, std::move(kernel), &exchange, &up, &hash, nullptr);
  std::uint64_t served = 0;
  for (int i = 0; i < reps + 1; ++i) {
    (void)worker.step();  // asks
    (void)exchange.serve(hash, ++served);
    (void)worker.step();  // the cycle
  }
  const double ours = static_cast<double>(worker.counters().service.percentile_ns(0.5)) / 1e6;
  torch::Tensor pts = torch::randn({PointNetKernel::kPoints, 3});
  pts = pts / pts.norm(2, 1).max();
  torch::NoGradGuard ng;
  set_torch_threads(1);
  const torch::Tensor x = pts.t().unsqueeze(0).contiguous();
  const double torch_ms = median_ms(reps, [&] { model->forward(x); });
  Comparison c =
      make_comparison("seg_worker_cycle_" + std::to_string(n / 1000) + "k", "ms", "lower", ours);
  c.anchors = {{"libtorch_1_thread_forward", torch_ms}};
  c.description = "segmentation worker cycle on a " + std::to_string(n) +
                  "-voxel region (crop, FPS to 1024, Eigen kernel x 4 rotations, labels carried "
                  "back, cut-out; "
                  "median of the worker's own timing) vs libtorch's single-thread forward alone";
  c.details = {{"region_voxels", json_number(static_cast<double>(n))},
               {"rotations", json_number(kRotations)},
               {"cycles", json_number(static_cast<double>(worker.cycles()))},
               {"p99_ms", json_number(worker.counters().service.percentile_ns(0.99) / 1e6)},
               {"default_budget_ms", json_number(250)}};
  write_comparison(args.out_dir, c);
}
}  // namespace

int main(int argc, char** argv) {
  keep_torch_allocations_on_the_heap();
  BenchArgs args = parse_bench_args(&argc, argv);
  int reps = 30;
  std::string weights;
  for (int i = 1; i < argc; ++i) {
    if (std::strcmp(argv[i], "--repetitions") == 0 && i + 1 < argc) reps = std::atoi(argv[++i]);
    if (std::strcmp(argv[i], "--weights") == 0 && i + 1 < argc) weights = argv[++i];
  }
  if (args.help) {
    std::printf(
        "echosight_bench_seg: PointNet kernel vs libtorch latency, FPS 1024 of 50k, worker "
        "cycle on 20k / 50k voxel regions.\n"
        "usage: echosight_bench_seg [options]\n%s  --repetitions N   timed runs per "
        "figure (median; default 30)\n"
        "  --weights FILE    also pointnet_kernel_latency_shipped: these weights (the shipped\n"
        "                    inference/weights/pointnet_seg_cpu.esw, as bench/run passes) on\n"
        "                    a procedural airplane scene\n",
        common_usage());
    return 0;
  }
  g_fma_peak_gmacs = fma_peak_gmacs();
  std::fprintf(stderr, "echosight_bench_seg: core FMA peak %.1f G multiply-adds/s\n",
               g_fma_peak_gmacs);
  bench_fps(args, reps);
  bench_network(args, "cpu", reps);
  bench_network(args, "cpu_skip0", reps);
  bench_network(args, "paper", reps);
  if (!weights.empty()) bench_shipped(args, weights, reps);
  bench_worker(args, 20000, reps);
  bench_worker(args, 50000, reps);
  return 0;
}
