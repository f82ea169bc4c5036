// echosight_bench_echo: the per-frame kernels on one core.
//   echo filter alone (frames/s; anchor: the same filter with its scalar beam walk, where the
//   default walks eight beams at a time in AVX2), back-projection alone (points/s), echo filter +
//   back-projection together (frames/s, target: at least 3000 frames/s on one core), and the
//   simulator's own render of one frame (ms; no anchor: the paced tests and the simulated
//   source need it well under the 16.7 ms frame period at 60 frames/s).
// Inputs: 820 x 616 fan frames rendered by the simulator once at start-up (or synthesized with
// --frames-from synthetic, or when the simulator is not available), cycled through so each
// iteration reads a frame that is not hot in cache, as the pipeline's echo filter does.
// Kernels and parameters are the daemon's defaults (the config with no file).
#include <benchmark/benchmark.h>

#include <cstdio>
#include <cstring>
#include <memory>
#include <string>
#include <vector>

#include "bench/bench_common.h"
#include "bench/fan_frames.h"
#include "bench/gbench_collect.h"
#include "pipeline/config/config.h"
#include "pipeline/echo/back_projector.h"
#include "pipeline/echo/echo_filter.h"
#include "pipeline/geometry/rigid.h"
#include "pipeline/runtime/clock.h"
#include "pipeline/sim/fan_renderer.h"
#include "pipeline/sim/simulation.h"

using namespace echosight;
using namespace echosight::bench;

namespace {

struct Inputs {
  FrameSet set;
  std::unique_ptr<EchoFilter> filter;
  std::unique_ptr<EchoFilter> scalar_filter;  // the anchor: the same filter, scalar beam walk
  std::unique_ptr<BackProjector> projector;
  std::vector<std::unique_ptr<EchoBatchMsg>> batches;  // each frame's echoes and pose
  std::unique_ptr<PointBatchMsg> points;
  double echoes_per_frame = 0;
};

void set_pose(EchoBatchMsg* b, const Eigen::Isometry3d& pose) {
  to_arrays(pose, b->header.tracked_to_base_position_m, b->header.tracked_to_base_xyzw);
}

void bm_echo_filter(benchmark::State& state, Inputs* in, EchoFilter* filter) {
  const std::size_t n = in->set.frames.size();
  std::size_t i = 0;
  Echo out[kMaxBeams];
  EchoFrameStats stats;
  for (auto _ : state) {
    const std::uint32_t c = filter->process(in->set.frames[i].data(), out, &stats);
    benchmark::DoNotOptimize(c);
    benchmark::ClobberMemory();
    if (++i == n) i = 0;
  }
  state.SetItemsProcessed(state.iterations());
  state.SetLabel("frames");
}

void bm_back_projection(benchmark::State& state, Inputs* in) {
  const std::size_t n = in->batches.size();
  std::size_t i = 0;
  std::int64_t points = 0;
  for (auto _ : state) {
    points += in->projector->project(*in->batches[i], in->points.get());
    benchmark::ClobberMemory();
    if (++i == n) i = 0;
  }
  state.SetItemsProcessed(points);
  state.counters["frames_per_second"] =
      benchmark::Counter(static_cast<double>(state.iterations()), benchmark::Counter::kIsRate);
  state.SetLabel("points");
}

void bm_echo_plus_back_projection(benchmark::State& state, Inputs* in) {
  const std::size_t n = in->set.frames.size();
  std::size_t i = 0;
  EchoBatchMsg batch;
  EchoFrameStats stats;
  std::int64_t points = 0;
  for (auto _ : state) {
    // What the echo filter and back-projector stages do per frame, minus the rings.
    batch.header.count = in->filter->process(in->set.frames[i].data(), batch.echoes, &stats);
    set_pose(&batch, in->set.poses[i]);
    points += in->projector->project(batch, in->points.get());
    benchmark::ClobberMemory();
    if (++i == n) i = 0;
  }
  state.SetItemsProcessed(state.iterations());
  state.counters["points_per_second"] =
      benchmark::Counter(static_cast<double>(points), benchmark::Counter::kIsRate);
  state.SetLabel("frames");
}

// The full image model of the default scan (every beam, three elevation rays, speckle and
// noise) on frames spread over the whole scan, so ray casts over the bed and the objects both
// count; no state is carried between frames, so the order does not matter.
struct RenderInputs {
  std::shared_ptr<const Simulation> sim;
  std::unique_ptr<FanRenderer> renderer;
  std::vector<std::uint8_t> image;
  std::vector<std::uint64_t> frames;
};

void bm_sim_render(benchmark::State& state, RenderInputs* in) {
  std::size_t i = 0;
  for (auto _ : state) {
    const std::uint64_t k = in->frames[i];
    in->renderer->render(seconds_from_ns(in->sim->frame_time_ns(k)), k, in->image.data());
    benchmark::ClobberMemory();
    if (++i == in->frames.size()) i = 0;
  }
  state.SetItemsProcessed(state.iterations());
  state.SetLabel("frames");
}

void usage() {
  std::printf(
      "echosight_bench_echo: echo filter, back-projection and simulator render throughput on "
      "one core.\n"
      "usage: echosight_bench_echo [options] [Google Benchmark flags]\n%s"
      "  --frames N          input frames, cycled through (default 48)\n"
      "  --frames-from SRC   sim (default; falls back to synthetic if the simulator fails) or "
      "synthetic\n\n",
      common_usage());
}

}  // namespace

int main(int argc, char** argv) {
  BenchArgs args = parse_bench_args(&argc, argv);
  std::string frames_text = "48";
  std::string from = "sim";
  take_string_options(&argc, argv, {{"frames", &frames_text}, {"frames-from", &from}});
  if (args.help) usage();
  if (!init_google_benchmark(argc, argv, "1")) return 2;
  const int n_frames = std::atoi(frames_text.c_str());
  if (n_frames < 1 || (from != "sim" && from != "synthetic")) {
    usage();
    return 2;
  }
  const int core = pin_to_one_core(args.core);

  const ConfigResult cr = load_config("");
  if (!cr.errors.empty()) {
    std::fprintf(stderr, "echosight_bench_echo: default config invalid: %s\n",
                 cr.errors[0].c_str());
    return 1;
  }
  const Config& cfg = cr.config;
  Inputs in;
  const TimeNs t0 = monotonic_ns();
  if (from == "sim") {
    std::string why;
    in.set = simulator_frames(cfg, n_frames, &why);
    if (in.set.frames.empty())
      std::fprintf(
          stderr,
          "echosight_bench_echo: simulator frames unavailable (%s); using synthetic frames\n",
          why.c_str());
  }
  if (in.set.frames.empty()) in.set = synthetic_frames(cfg.fan, n_frames, 11);
  std::fprintf(stderr,
               "echosight_bench_echo: %zu frames %dx%d from %s in %.1f s, pinned to CPU %d\n",
               in.set.frames.size(), in.set.width, in.set.height, in.set.origin.c_str(),
               seconds_from_ns(monotonic_ns() - t0), core);

  in.filter = std::make_unique<EchoFilter>(cfg.fan, cfg.echo);
  in.scalar_filter = std::make_unique<EchoFilter>(cfg.fan, cfg.echo, /*allow_simd=*/false);
  in.projector = std::make_unique<BackProjector>(cfg.fan, cfg.echo.beams, cfg.image_to_probe,
                                                 cfg.probe_to_flange);
  in.points = std::make_unique<PointBatchMsg>();
  std::uint64_t echoes = 0;
  for (std::size_t i = 0; i < in.set.frames.size(); ++i) {
    auto b = std::make_unique<EchoBatchMsg>();
    EchoFrameStats stats;
    b->header.count = in.filter->process(in.set.frames[i].data(), b->echoes, &stats);
    b->header.frame_seq = i;
    set_pose(b.get(), in.set.poses[i]);
    echoes += b->header.count;
    in.batches.push_back(std::move(b));
  }
  in.echoes_per_frame = static_cast<double>(echoes) / static_cast<double>(in.set.frames.size());
  std::fprintf(stderr, "echosight_bench_echo: %.1f echoes per frame of %d beams\n",
               in.echoes_per_frame, cfg.echo.beams);
  if (in.echoes_per_frame < 0.1 * cfg.echo.beams)
    std::fprintf(stderr,
                 "echosight_bench_echo: warning: fewer than 10%% of the beams have an echo; "
                 "the figures would not be representative\n");

  RenderInputs render;
  try {
    render.sim = Simulation::create(default_sim_config());
    render.renderer = std::make_unique<FanRenderer>(render.sim);
    render.image.resize(static_cast<std::size_t>(render.renderer->width()) *
                        static_cast<std::size_t>(render.renderer->height()));
    const std::uint64_t count = render.sim->frame_count(), spread = 60;
    for (std::uint64_t i = 0; i < spread && i < count; ++i)
      render.frames.push_back(i * (count / spread));
  } catch (const std::exception& e) {
    std::fprintf(stderr, "echosight_bench_echo: no sim_render (%s)\n", e.what());
    render.renderer.reset();
  }

  benchmark::RegisterBenchmark("echo_filter", bm_echo_filter, &in, in.filter.get());
  benchmark::RegisterBenchmark("echo_filter_scalar", bm_echo_filter, &in, in.scalar_filter.get());
  benchmark::RegisterBenchmark("back_projection", bm_back_projection, &in);
  benchmark::RegisterBenchmark("echo_filter_plus_back_projection", bm_echo_plus_back_projection,
                               &in);
  if (render.renderer && !render.frames.empty())
    benchmark::RegisterBenchmark("sim_render", bm_sim_render, &render);
  CollectingReporter rep;
  benchmark::RunSpecifiedBenchmarks(&rep);
  benchmark::Shutdown();

  const std::string frames_desc = json_string(in.set.origin);
  auto common_details = [&](Comparison* c) {
    c->details.emplace_back("frames_source", frames_desc);
    c->details.emplace_back("frames", std::to_string(in.set.frames.size()));
    c->details.emplace_back("image_size", json_string(std::to_string(in.set.width) + "x" +
                                                      std::to_string(in.set.height)));
    c->details.emplace_back("beams", std::to_string(cfg.echo.beams));
    c->details.emplace_back("samples_per_beam", std::to_string(cfg.echo.samples));
    c->details.emplace_back("echoes_per_frame", json_number(in.echoes_per_frame));
    c->details.emplace_back("pinned_cpu", std::to_string(core));
    c->details.emplace_back("timing",
                            json_string("Google Benchmark, CPU time of the pinned thread"));
  };
  try {
    if (rep.ran("echo_filter")) {
      Comparison c = make_comparison("echo_filter_frames", "frames/s", "higher",
                                     rep.items_per_second("echo_filter"));
      c.description = "EchoFilter::process on one 820x616 frame (daemon defaults), one core";
      if (rep.ran("echo_filter_scalar"))
        c.anchors.push_back({"scalar_beam_walk", rep.items_per_second("echo_filter_scalar")});
      common_details(&c);
      c.details.emplace_back("beam_walk",
                             json_string(in.filter->uses_simd() ? "AVX2, eight beams at a time"
                                                                : "scalar (no AVX2 on this CPU)"));
      write_comparison(args.out_dir, c);
    }
    if (rep.ran("back_projection")) {
      Comparison c = make_comparison("back_projection_points", "points/s", "higher",
                                     rep.items_per_second("back_projection"));
      c.description =
          "BackProjector::project of one frame's echoes (pose from the batch), one core";
      common_details(&c);
      c.details.emplace_back("frames_per_second",
                             json_number(rep.counter("back_projection", "frames_per_second")));
      write_comparison(args.out_dir, c);
    }
    if (rep.ran("echo_filter_plus_back_projection")) {
      Comparison c =
          make_comparison("echo_filter_plus_back_projection_frames", "frames/s", "higher",
                          rep.items_per_second("echo_filter_plus_back_projection"));
      c.description = "echo filter then back-projection of each frame, one core";
      c.targets.push_back(
          {"echo filter + back-projection at least 3000 frames/s on one core", "", 3000});
      common_details(&c);
      c.details.emplace_back(
          "points_per_second",
          json_number(rep.counter("echo_filter_plus_back_projection", "points_per_second")));
      write_comparison(args.out_dir, c);
    }
    if (rep.ran("sim_render") && rep.items_per_second("sim_render") > 0) {
      Comparison c = make_comparison("sim_render_frame", "ms", "lower",
                                     1e3 / rep.items_per_second("sim_render"));
      c.description =
          "FanRenderer::render of one frame of the default scan (the full image model), one core";
      c.details.emplace_back("beams", std::to_string(render.renderer->beams()));
      c.details.emplace_back("elevation_rays",
                             std::to_string(render.sim->config().render.elevation_rays));
      c.details.emplace_back("image_size",
                             json_string(std::to_string(render.renderer->width()) + "x" +
                                         std::to_string(render.renderer->height())));
      c.details.emplace_back("frames", std::to_string(render.frames.size()));
      c.details.emplace_back("pinned_cpu", std::to_string(core));
      c.details.emplace_back("timing",
                             json_string("Google Benchmark, CPU time of the pinned thread"));
      write_comparison(args.out_dir, c);
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "echosight_bench_echo: %s\n", e.what());
    return 1;
  }
  return 0;
}
