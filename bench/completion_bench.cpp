// echosight_bench_completion: the multi-view completion generator's Eigen kernel against the
// libtorch generator on the same weights (cpu preset: 4 views of 128 x 128; both single
// threaded: at::set_num_threads(1), eval, no grad, batch 1), and the completion cycle of one
// object (ObjectCompleter: normalise, project into the 4 views, kernel, back-project with
// erosion and outlier removal). CPU time of the calling thread per call (the 2-core
// development machine is shared: wall time would count others' work; libtorch keeps a second
// thread that burns CPU of its own even at one intra-op thread, left out here, so the anchor
// is libtorch at its cheapest), median of repeated runs, kernel and libtorch runs interleaved
// so drifting load hits both alike; process CPU and wall medians in details.
#include <time.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <random>
#include <string>
#include <vector>

#include "bench/bench_common.h"
#include "bench/torch_anchor.h"
#include "inference/completion/multi_view.h"
#include "inference/completion/mvpcc_kernel.h"
#include "inference/completion/object_completer.h"
#include "inference/completion/projection.h"
#include "inference/training/mvpcc_torch.h"

using namespace echosight;
using namespace echosight::bench;
using namespace echosight::completion;

namespace {

double clock_ms(clockid_t clock) {
  timespec t{};
  clock_gettime(clock, &t);
  return double(t.tv_sec) * 1e3 + double(t.tv_nsec) * 1e-6;
}
double wall_ms() {
  return std::chrono::duration<double, std::milli>(
             std::chrono::steady_clock::now().time_since_epoch())
      .count();
}
double median(std::vector<double> v) {
  std::nth_element(v.begin(), v.begin() + long(v.size() / 2), v.end());
  return v[v.size() / 2];
}

struct Timing {
  std::vector<double> cpu, process, wall;  // this thread's CPU, the process's CPU, wall
};
template <typename F>
void time_once(Timing* t, F&& f) {
  const double c = clock_ms(CLOCK_THREAD_CPUTIME_ID), p = clock_ms(CLOCK_PROCESS_CPUTIME_ID);
  const double w = wall_ms();
  f();
  t->cpu.push_back(clock_ms(CLOCK_THREAD_CPUTIME_ID) - c);
  t->process.push_back(clock_ms(CLOCK_PROCESS_CPUTIME_ID) - p);
  t->wall.push_back(wall_ms() - w);
}

// The generator (eval mode) and its weight file: the file given with --weights (the shipped
// model), else the cpu preset's own initialisation (enough to time the kernel).
struct Network {
  MvpccGenerator g{nullptr};
  seg::WeightFile file;
  bool trained = false;
  std::string source;  // for the details: the file, or "untrained"
};
Network make_network(const std::string& path) {
  Network n;
  MvpccSpec spec = MvpccSpec::cpu();
  std::string error;
  if (!path.empty()) {
    seg::WeightLoad w = seg::read_weight_file(path);
    if (w.error.empty() && MvpccSpec::parse(w.file.architecture, &spec, &error)) {
      n.g = MvpccGenerator(spec);
      error = n.g->import_weights(w.file);
    } else if (error.empty()) {
      error = w.error;
    }
    if (!error.empty()) {
      std::fprintf(stderr, "echosight_bench_completion: %s: %s\n", path.c_str(), error.c_str());
      std::exit(1);
    }
    n.file = std::move(w.file);
    n.trained = true;
    n.source = path;
  } else {
    torch::manual_seed(1);
    n.g = MvpccGenerator(spec);
    n.file = n.g->export_weights();
    n.source = "untrained (seed 1)";
  }
  n.g->eval();
  return n;
}

std::unique_ptr<MvpccKernel> load_kernel(const seg::WeightFile& w) {
  std::string error;
  auto kernel = MvpccKernel::load(w, &error);
  if (!kernel) {
    std::fprintf(stderr, "echosight_bench_completion: %s\n", error.c_str());
    std::exit(1);
  }
  return kernel;
}

// A partial object the worker would send: one side of a 0.3 m sphere, n points, metres.
std::vector<float> partial_object(std::size_t n) {
  std::mt19937 rng(3);
  std::normal_distribution<float> u(0.0f, 1.0f);
  std::vector<float> xyz;
  while (xyz.size() < 3 * n) {
    Eigen::Vector3f p(u(rng), u(rng), u(rng));
    p = 0.15f * p.normalized();
    if (p.x() + 0.5f * p.z() < 0.02f) continue;
    xyz.insert(xyz.end(), {p.x() + 1.0f, p.y() - 0.5f, p.z() + 0.2f});
  }
  return xyz;
}

void bench_kernel(const BenchArgs& args, Network& net, int reps) {
  MvpccGenerator& g = net.g;
  const MvpccSpec spec = g->spec();
  auto kernel = load_kernel(net.file);
  // Input views of a projected partial object, as the worker feeds them.
  std::vector<Eigen::Vector3f> pts;
  const std::vector<float> xyz = partial_object(2500);
  for (std::size_t i = 0; i < xyz.size(); i += 3)
    pts.emplace_back((xyz[i] - 1.0f) / 0.3f, (xyz[i + 1] + 0.5f) / 0.3f,
                     (xyz[i + 2] - 0.2f) / 0.3f);
  const MultiView in = project_points(ViewRig(spec.size, spec.size), pts);
  std::vector<float> out(kernel->values_per_call());

  set_torch_threads(1);
  torch::NoGradGuard ng;
  const torch::Tensor x =
      torch::from_blob(const_cast<float*>(in.data.data()), {1, spec.views, spec.size, spec.size, 3})
          .permute({0, 1, 4, 2, 3})
          .contiguous();
  Timing ours, theirs;
  // Warm-up: libtorch's first forwards are slower (its allocations page-fault until glibc's
  // mmap threshold has grown past its tensors' sizes).
  for (int i = 0; i < 10; ++i) {
    kernel->run(in.data.data(), out.data());
    g->forward(x);
  }
  for (int i = 0; i < reps; ++i) {
    time_once(&ours, [&] { kernel->run(in.data.data(), out.data()); });
    time_once(&theirs, [&] { g->forward(x); });
  }
  const double ours_ms = median(ours.cpu), torch_ms = median(theirs.cpu);
  Comparison c = make_comparison("completion_kernel_latency_cpu", "ms", "lower", ours_ms);
  c.anchors = {{"libtorch_1_thread", torch_ms}};
  c.description =
      "completion generator, cpu preset (4 views of 128 x 128 x 3): Eigen kernel (1 thread) vs "
      "libtorch forward (1 thread, eval, no grad, batch 1) on the same weights; CPU time of the "
      "calling thread per call, median";
  c.targets = {{"kernel at most 0.5x libtorch's single-thread CPU time", "libtorch_1_thread", 2.0}};
  c.details = {{"architecture", json_string(spec.architecture())},
               {"weights", json_string(net.source)},
               {"repetitions", json_number(reps)},
               {"ours_wall_ms", json_number(median(ours.wall))},
               {"libtorch_wall_ms", json_number(median(theirs.wall))},
               {"ours_process_cpu_ms", json_number(median(ours.process))},
               {"libtorch_process_cpu_ms", json_number(median(theirs.process))},
               {"ratio_ours_over_libtorch", json_number(ours_ms / torch_ms)}};
  write_comparison(args.out_dir, c);
  std::printf(
      "completion kernel %.2f ms, libtorch %.2f ms (thread CPU; process CPU %.2f / %.2f): ratio "
      "%.3f\n",
      ours_ms, torch_ms, median(ours.process), median(theirs.process), ours_ms / torch_ms);
}

// Share of the pixels of views that are foreground (multi_view.h's test).
double foreground_share(const MultiView& views) {
  return double(views.foreground_count()) / double(views.pixel_count());
}

// The generator's weights with the output conv's biases shifted so that completing `xyz` gives
// about `points` points: an untrained network paints (nearly) every pixel, which would time the
// back-projection of 65 536 points instead of an object's few thousand.
seg::WeightFile weights_giving(MvpccGenerator& g, const std::vector<float>& xyz,
                               std::size_t points) {
  const seg::WeightFile base = g->export_weights();
  seg::WeightFile w = base;
  auto bias = std::find_if(w.tensors.begin(), w.tensors.end(),
                           [](const seg::WeightTensor& t) { return t.name == "out.bias"; });
  double lo = -30, hi = 30;  // more shift, more foreground
  for (int it = 0; it < 25; ++it) {
    const double mid = 0.5 * (lo + hi);
    for (std::size_t c = 0; c < 3; ++c) bias->data[c] = base.find("out.bias")->data[c] + float(mid);
    std::string error;
    ObjectCompleter probe(MvpccKernel::load(w, &error), xyz.size() / 3);
    (probe.complete(xyz.data(), xyz.size() / 3) > points ? hi : lo) = mid;
  }
  for (std::size_t c = 0; c < 3; ++c) bias->data[c] = base.find("out.bias")->data[c] + float(lo);
  return w;
}

// The cycle the worker runs per object: ObjectCompleter::complete on a 2500-point partial
// object in metres, giving about 3300 points (the dataset's truth views average 3305,
// docs/completion.md).
// With symmetry (the worker's default) the mirror-plane search and the fusion are in the cycle
// (completion_cycle_cpu); without, the network's points alone (..._network_alone).
void bench_cycle(const BenchArgs& args, Network& net, int reps, bool symmetry) {
  const std::size_t n = 2500;
  const std::vector<float> xyz = partial_object(n);
  SymmetryOptions sym;
  sym.enabled = symmetry;
  ObjectCompleter completer(load_kernel(net.trained ? net.file : weights_giving(net.g, xyz, 3300)),
                            n, BackProjectOptions{}, sym);
  CompletionStats stats;
  std::size_t points = completer.complete(xyz.data(), n, &stats);  // warm-up
  Timing t;
  for (int i = 0; i < reps; ++i)
    time_once(&t, [&] { points = completer.complete(xyz.data(), n, &stats); });
  const std::string name = symmetry ? "completion_cycle_cpu" : "completion_cycle_cpu_network_alone";
  Comparison c = make_comparison(name, "ms", "lower", median(t.cpu));
  c.description =
      "completion of one 2500-point partial object (ObjectCompleter: normalise, project into "
      "4 views of 128 x 128, Eigen kernel, back-project on the pixels' rays into the views' "
      "visual hull with the input points, erosion and outlier removal" +
      std::string(symmetry ? "; then the mirror-plane search and the fusion of the confirmed "
                             "reflections with the network's points in the gaps"
                           : "; no symmetry fusion") +
      "), cpu preset, 1 thread, " +
      std::string(net.trained ? "the --weights network"
                              : "an untrained network biased to give about 3300 points") +
      "; CPU time of the thread per call, median";
  c.details = {
      {"weights", json_string(net.trained ? net.source : "untrained, biased to 3300 points")},
      {"input_points", json_number(double(n))},
      {"output_foreground_share", json_number(foreground_share(completer.output_views()))},
      {"output_points", json_number(double(points))},
      {"foreground_pixels", json_number(double(stats.back.foreground))},
      {"outliers_removed", json_number(double(stats.back.outliers))},
      {"moved_into_hull", json_number(double(stats.back.moved))},
      {"off_the_hull", json_number(double(stats.back.inconsistent))},
      {"reflections_kept", json_number(double(stats.symmetry.kept))},
      {"network_points_added", json_number(double(stats.symmetry.network_added))},
      {"wall_ms", json_number(median(t.wall))},
      {"repetitions", json_number(reps)}};
  write_comparison(args.out_dir, c);
  std::printf("%s %.2f ms (thread CPU), %zu points out of %zu\n", name.c_str(), median(t.cpu),
              points, n);
}

}  // namespace

int main(int argc, char** argv) {
  keep_torch_allocations_on_the_heap();
  BenchArgs args = parse_bench_args(&argc, argv);
  int reps = 20;
  std::string weights;
  for (int i = 1; i < argc; ++i) {
    if (std::strcmp(argv[i], "--repetitions") == 0 && i + 1 < argc) reps = std::atoi(argv[++i]);
    if (std::strcmp(argv[i], "--weights") == 0 && i + 1 < argc) weights = argv[++i];
  }
  if (args.help) {
    std::printf(
        "echosight_bench_completion: completion kernel vs libtorch latency (cpu preset, 1 "
        "thread each), one object's completion cycle.\n"
        "usage: echosight_bench_completion [options]\n%s  --repetitions N   timed runs per "
        "figure (median; default 20)\n  --weights FILE    a generator weight file (e.g. the "
        "shipped inference/weights/mvpcc_cpu.esw) instead of an untrained network\n",
        common_usage());
    return 0;
  }
  // Before any torch op: a pool started with more threads would keep them (and their spinning)
  // for the whole run.
  set_torch_threads(1);
  Network net = make_network(weights);
  bench_kernel(args, net, reps);
  bench_cycle(args, net, reps, true);
  bench_cycle(args, net, reps, false);
  return 0;
}
