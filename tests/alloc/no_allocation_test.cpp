// Proof of the hot-path rule: no heap allocation in the grabber-to-hash stages once they are
// past warm-up. Every malloc / operator new of the process is counted (counting_allocator.cpp);
// the ones made on a stage thread in steady state must be zero over a whole simulated scan.
#include <gtest/gtest.h>

#include <memory>
#include <vector>

#include "pipeline/apps/record_output.h"
#include "pipeline/apps/source_factory.h"
#include "pipeline/config/config.h"
#include "pipeline/graph/pipeline.h"
#include "pipeline/health/calib_health_stage.h"
#include "pipeline/runtime/stage_runner.h"
#include "tests/alloc/counting_allocator.h"
// PointNet segmentation (issue #6).
#include <cmath>

#include "inference/fps.h"
#include "inference/kernel/pointnet_kernel.h"
#include "inference/region_segmenter.h"
#include "inference/seg_classes.h"
#include "inference/worker/segmentation_worker.h"
#include "pipeline/igtl/igtl_server_stage.h"
#include "pipeline/mcap/mcap_writer.h"
#include "pipeline/messages/inference_results.h"
#include "pipeline/messages/latest_results.h"
#include "pipeline/output/checkpoint_writer.h"
#include "pipeline/record/recorder_stage.h"
#include "pipeline/runtime/alloc_probe.h"
#include "pipeline/voxel/voxel_labels.h"
// Multi-view completion (issue #7).
#include <chrono>
#include <thread>
// The live video path (issue #27).
#include <arpa/inet.h>
#include <fcntl.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <unistd.h>

#include <filesystem>
#include <string>

#include "inference/completion/mvpcc_kernel.h"
#include "pipeline/sources/y4m_pipe_source.h"
#include "tests/completion/mvpcc_test_weights.h"
#include "tests/inference/positional_weights.h"

using namespace echosight;
using echosight::test::g_steady_allocations;

namespace {

// A stage that allocates on every step: shows the probe counts what it must.
class AllocatingStage final : public Stage {
 public:
  AllocatingStage() : Stage("allocating") {}
  Step step() noexcept override {
    if (++steps_ > 100) return Step::kFinished;
    sink_.push_back(std::make_unique<int>(steps_));
    return Step::kWorked;
  }

 private:
  int steps_ = 0;
  std::vector<std::unique_ptr<int>> sink_;
};

}  // namespace

TEST(NoAllocation, TheProbeSeesAllocationsOnAStageThread) {
  const std::uint64_t before = g_steady_allocations.load();
  AllocatingStage s;
  {
    StageRunner r(&s, ThreadSpec{"alloc-probe", -1, false, 0});
    r.start();
    r.join();
  }
  EXPECT_GE(g_steady_allocations.load() - before, 80u)
      << "the counting allocator is not interposed";
}

TEST(NoAllocation, GrabberToHashStagesAllocateNothingInSteadyState) {
  ConfigResult cr = load_config("");
  ASSERT_TRUE(cr.errors.empty());
  Config cfg = cr.config;
  cfg.sim = quick_sim_config();
  cfg.run.realtime_playback = false;
  Sources src = make_sources(cfg);
  Pipeline p(cfg, std::move(src.frames), std::move(src.poses), /*pace=*/false, /*realtime=*/false);
  const std::uint64_t before = g_steady_allocations.load();
  p.start();
  p.join();
  const std::uint64_t during = g_steady_allocations.load() - before;
  const auto totals = p.frame_totals();
  ASSERT_GT(totals.used, 100u) << "the scan must run long enough to be in steady state";
  // The evidence map's carving (issue #22) runs on the hash stage's thread: on by default.
  ASSERT_TRUE(cfg.voxel.occupancy.enabled);
  EXPECT_GT(p.hash_stage().carve_counts().voxel_updates, 0u) << "the beams carved";
  for (const Stage* s : p.stages())
    EXPECT_GT(s->counters().in(), static_cast<std::uint64_t>(StageRunner::kWarmupSteps))
        << s->name();
  EXPECT_EQ(during, 0u) << "heap allocations on stage threads after warm-up";
  // The live calibration health monitor (on by default) ran on its own thread over the scan.
  ASSERT_NE(p.calib_health(), nullptr);
  EXPECT_EQ(p.calib_health()->counters().in(), totals.used) << "lossless: every batch";
}

// Issue #25 item 3: the health stage's step (the grid sums, the pass logic and a figure at each
// pass end: eigenproblems, nth_element over the distances) allocates nothing.
TEST(NoAllocation, CalibHealthStageStepAllocatesNothing) {
  CalibHealthParams params;
  params.baseline_figures = 1;
  SpscRing<PointBatchMsg> tap(4);
  CalibHealthStage stage(params, &tap, nullptr);
  TimeNs t = 1'000'000'000;
  const std::uint64_t before = g_steady_allocations.load();
  echosight::alloc_probe::tls_steady_stage = true;
  for (int pass = 0; pass < 4; ++pass) {
    for (int f = 0; f <= 100; ++f) {
      const double x = pass % 2 == 0 ? 0.001 * f : 0.1 - 0.001 * f;  // serpentine passes
      PointBatchMsg* b = tap.claim();
      ASSERT_NE(b, nullptr);
      b->header.t_capture_ns = t;
      b->header.tracked_to_base_position_m[0] = x;
      b->header.tracked_to_base_position_m[1] = 0.05;
      b->header.tracked_to_base_position_m[2] = 0.15;
      b->header.count = 100;
      for (int i = 0; i < 100; ++i)
        b->points[i] = {static_cast<float>(x), 0.001f * static_cast<float>(i),
                        0.03f + 0.0001f * static_cast<float>((i * 7 + f) % 5), 10, 0};
      tap.publish();
      (void)stage.step();
      t += 33'333'333;
    }
  }
  tap.close();
  while (stage.step() != Stage::Step::kFinished) {
  }
  stage.finish();
  echosight::alloc_probe::tls_steady_stage = false;
  EXPECT_EQ(g_steady_allocations.load() - before, 0u);
  EXPECT_EQ(stage.figure().passes, 4u);
  EXPECT_GE(stage.figure().evaluations, 3u);
  EXPECT_EQ(stage.figure().state, CalibHealthState::kOk) << stage.figure().reason;
}

// Issue #24: with the session recorder on, the acquisition stages (the grabber and pose reader
// now copying into the record taps) and the recorder itself still allocate nothing.
TEST(NoAllocation, AcquisitionWithTheRecorderAllocatesNothingInSteadyState) {
  ConfigResult cr = load_config("");
  ASSERT_TRUE(cr.errors.empty());
  Config cfg = cr.config;
  cfg.sim = quick_sim_config();
  cfg.run.realtime_playback = false;
  cfg.record.path = (std::filesystem::temp_directory_path() / "es_alloc_pipeline.mcap").string();
  cfg.record.flush_s = 0.05;
  cfg.record.scene_period_s = 0.2;
  cfg.record.status_period_s = 0;  // the status feed is published by the main thread's loop
  Sources src = make_sources(cfg);
  Pipeline p(cfg, std::move(src.frames), std::move(src.poses), /*pace=*/false, /*realtime=*/false);
  RecordOutput rec(cfg, "", {}, &p);
  const std::uint64_t before = g_steady_allocations.load();
  p.start();
  p.join();
  const std::uint64_t during = g_steady_allocations.load() - before;
  ASSERT_TRUE(rec.close()) << rec.error();
  ASSERT_GT(p.frame_totals().used, 100u);
  EXPECT_EQ(rec.recorder().frames(), p.frame_totals().in) << "lossless: every frame recorded";
  EXPECT_GT(rec.recorder().scenes(), 0u);
  EXPECT_EQ(rec.recorder().dropped(), p.hash_stage().tap_full()) << "only point batches may miss";
  EXPECT_EQ(during, 0u) << "heap allocations on stage threads after warm-up";
}

// PointNet kernel (issue #6): buffers and GEMM packing space are allocated at load; run(), the
// bucketed farthest point sampler and the region segmenter (the worker's step) allocate nothing.
TEST(NoAllocation, PointNetKernelFpsAndRegionSegmenterAllocateNothingPerCall) {
  using namespace echosight::seg;
  for (const PointNetSpec& spec :
       {PointNetSpec::cpu(kSegClassCount), PointNetSpec::paper(kSegClassCount)}) {
    WeightFile w;
    w.architecture = spec.architecture();
    for (const DenseLayer& d : spec.layers()) {
      w.tensors.push_back({d.name + ".weight",
                           {d.out, d.in},
                           std::vector<float>(std::size_t(d.out * d.in), 0.01f)});
      w.tensors.push_back(
          {d.name + ".bias", {d.out}, std::vector<float>(std::size_t(d.out), 0.1f)});
      if (d.batch_norm_relu)
        for (const char* s : {".bn.weight", ".bn.bias", ".bn.running_mean", ".bn.running_var"})
          w.tensors.push_back({d.name + s, {d.out}, std::vector<float>(std::size_t(d.out), 1.0f)});
    }
    std::string error;
    auto kernel = PointNetKernel::load(w, &error);
    ASSERT_TRUE(kernel) << error;
    kernel->set_rotations(4);  // the worker's default: the turned copies' buffers too
    std::vector<float> xyz(3 * 50000), logits(PointNetKernel::kPoints * std::size_t(spec.classes));
    for (std::size_t i = 0; i < xyz.size(); ++i) xyz[i] = float((i * 7919) % 1000) * 1e-3f;
    std::vector<std::uint32_t> picks(PointNetKernel::kPoints), nearest(50000);
    std::vector<std::uint8_t> labels(50000);
    FarthestPointSampler fps(50000);
    RegionSegmenter region(PointNetKernel::load(w, &error), 50000);
    const std::uint64_t before = g_steady_allocations.load();
    echosight::alloc_probe::tls_steady_stage = true;
    for (int i = 0; i < 3; ++i) {
      kernel->run(xyz.data(), logits.data());
      ASSERT_TRUE(
          fps.sample(xyz.data(), 50000, PointNetKernel::kPoints, 0, picks.data(), nearest.data()));
      ASSERT_TRUE(region.segment(xyz.data(), 50000, labels.data()));
    }
    echosight::alloc_probe::tls_steady_stage = false;
    EXPECT_EQ(g_steady_allocations.load() - before, 0u) << spec.architecture();
    EXPECT_TRUE(std::isfinite(logits[0]));
  }
}

// The segmentation worker's step (request, then a whole cycle on the snapshot: crop, segment,
// cut-out, counters, the hand-over of its result and cycle report to the publisher's slots, a
// budget command taken) on a 20 000-voxel map: everything the worker's thread does in echosightd
// (DDS's own serialisation runs on the publisher's thread).
TEST(NoAllocation, SegmentationWorkerStepAllocatesNothing) {
  using namespace echosight::seg;
  const PointNetSpec spec = PointNetSpec::cpu(kSegClassCount);
  WeightFile w;
  w.architecture = spec.architecture();
  for (const DenseLayer& d : spec.layers()) {
    w.tensors.push_back(
        {d.name + ".weight", {d.out, d.in}, std::vector<float>(std::size_t(d.out * d.in), 0.01f)});
    w.tensors.push_back({d.name + ".bias", {d.out}, std::vector<float>(std::size_t(d.out), 0.1f)});
    if (d.batch_norm_relu)
      for (const char* s : {".bn.weight", ".bn.bias", ".bn.running_mean", ".bn.running_var"})
        w.tensors.push_back({d.name + s, {d.out}, std::vector<float>(std::size_t(d.out), 1.0f)});
  }
  std::string error;
  VoxelHash hash(1 << 16, 0.001, 0.75);
  for (int i = 0; hash.size() < 20000; ++i)
    (void)hash.insert(0.001f * float(i % 200), 0.001f * float(i / 200 % 200),
                      0.001f * float(i / 40000), 10, 1);
  VoxelSnapshotExchange exchange(hash.max_voxels());
  struct Upstream final : Stage {
    Upstream() : Stage("upstream") {}
    Step step() noexcept override { return Step::kIdle; }
  } up;
  SegmentationWorkerParams p;
  p.cycle_period_s = 1e-6;
  p.budget_s = 3600;
  InferenceResults results(p.max_region_points, 0);
  SpscRing<WorkerCommand> commands(4);
  SegmentationWorker worker(p, PointNetKernel::load(w, &error), &exchange, &up, &hash, &results);
  worker.attach_commands(&commands);
  ASSERT_TRUE(commands.try_push({WorkerCommand::Kind::kSetBudget, 1800}));
  const std::uint64_t before = g_steady_allocations.load();
  echosight::alloc_probe::tls_steady_stage = true;
  for (std::uint64_t i = 1; i <= 3; ++i) {
    (void)worker.step();
    (void)exchange.serve(hash, i);
    (void)worker.step();
    if (results.next_segmentation()) results.done_segmentation();  // the publisher's side
  }
  echosight::alloc_probe::tls_steady_stage = false;
  EXPECT_EQ(g_steady_allocations.load() - before, 0u);
  EXPECT_EQ(worker.published(), 3u);
  EXPECT_EQ(results.dropped_segmentations(), 0u);
  EXPECT_EQ(results.last_cycle().published, 3u);
  EXPECT_DOUBLE_EQ(worker.budget_s(), 1800) << "the command was taken";
}

// The worker with the completer on (test weights, 32 x 32 views; positional PointNet weights so
// that there is an object to complete): segmentation, cut-out and completion of the object on
// each of three cycles, one period apart so that each completion has room (a long period: on a
// loaded machine a segmentation cycle of this map takes a good part of a second).
TEST(NoAllocation, SegmentationWorkerStepWithCompletionAllocatesNothing) {
  using namespace echosight::seg;
  std::string error;
  VoxelHash hash(1 << 16, 0.001, 0.75);
  for (int i = 0; hash.size() < 20000; ++i)
    (void)hash.insert(-0.1f + 0.001f * float(i % 200), 0.001f * float(i / 200 % 200),
                      0.001f * float(i / 40000), 10, 1);
  VoxelSnapshotExchange exchange(hash.max_voxels());
  struct Upstream final : Stage {
    Upstream() : Stage("upstream") {}
    Step step() noexcept override { return Step::kIdle; }
  } up;
  SegmentationWorkerParams p;
  p.cycle_period_s = 1.0;
  p.budget_s = 3600;
  p.completion.budget_s = 3600;
  auto kernel = echosight::completion::MvpccKernel::load(
      echosight::completion::test_support::mvpcc_test_weights({32, 8, 3, 4}), &error);
  ASSERT_TRUE(kernel) << error;
  auto completer =
      std::make_unique<echosight::completion::ObjectCompleter>(std::move(kernel), 2500);
  InferenceResults results(p.max_region_points, completer->max_output());
  // Issue #23: the record the run's files are written from, beside the DDS link, and the
  // labels-by-key the publisher gives the scene.
  LatestResults latest(p.max_region_points, completer->max_output());
  SinkTee sinks(&results, &latest);
  VoxelLabels by_key(p.max_region_points);
  SegmentationWorker worker(p, PointNetKernel::load(test_support::positional_weights(), &error),
                            &exchange, &up, &hash, &sinks, std::move(completer));
  const std::uint64_t before = g_steady_allocations.load();
  std::size_t labelled = 0;
  for (std::uint64_t i = 1; i <= 3; ++i) {
    echosight::alloc_probe::tls_steady_stage = true;
    (void)worker.step();
    (void)exchange.serve(hash, i);
    (void)worker.step();
    if (const SegmentationMsg* m = latest.segmentation()) {
      by_key.assign(m->keys, m->labels, m->count);
      for (std::size_t k = 0; k < hash.size(); ++k)
        labelled += by_key.label_of(hash.stored(k).key) != 0;
    }
    echosight::alloc_probe::tls_steady_stage = false;
    if (results.next_segmentation()) results.done_segmentation();
    if (results.next_completion()) results.done_completion();
    std::this_thread::sleep_for(std::chrono::milliseconds(1010));
  }
  EXPECT_EQ(g_steady_allocations.load() - before, 0u);
  EXPECT_EQ(worker.published(), 3u);
  EXPECT_EQ(worker.completions(), 3u) << "skipped " << worker.completions_skipped();
  EXPECT_EQ(results.dropped_completions(), 0u);
  EXPECT_GT(worker.completed_points(), 0u);
  EXPECT_GT(labelled, 0u);
  EXPECT_EQ(latest.completions(), 3u);
}

// The completion generator's kernel (issue #7): activations, im2col columns, tap rings and the
// GEMMs' packed weights and packing buffers are allocated at load; run() allocates nothing, on
// the shipped cpu preset and on a small network with odd widths (the GEMM's edge tiles).
TEST(NoAllocation, CompletionKernelRunAllocatesNothing) {
  using namespace echosight::completion;
  for (const MvpccSpec& spec : {MvpccSpec::cpu(), MvpccSpec{16, 3, 2, 2}}) {
    std::string error;
    auto kernel = MvpccKernel::load(test_support::mvpcc_test_weights(spec), &error);
    ASSERT_TRUE(kernel) << error;
    std::vector<float> in(kernel->values_per_call()), out(in.size());
    for (std::size_t i = 0; i < in.size(); ++i) in[i] = float((i * 7919) % 1000) * 1e-3f;
    const std::uint64_t before = g_steady_allocations.load();
    echosight::alloc_probe::tls_steady_stage = true;
    for (int i = 0; i < 3; ++i) kernel->run(in.data(), out.data());
    echosight::alloc_probe::tls_steady_stage = false;
    EXPECT_EQ(g_steady_allocations.load() - before, 0u) << spec.architecture();
    EXPECT_TRUE(std::isfinite(out[0]));
  }
}

// The live video path (issue #27): the own YUV4MPEG2 reader on a FIFO, as the grabber drives it,
// allocates nothing per frame: frames read whole or in parts, frames of another size, a line
// that is no header, a stream header in place, the writer going away and the end of the source.
TEST(NoAllocation, Y4mPipeSourceReadAllocatesNothing) {
  const std::string dir = testing::TempDir() + "/alloc_y4m";
  std::filesystem::create_directories(dir);
  const std::string fifo = dir + "/stream.y4m";
  std::filesystem::remove(fifo);
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
  constexpr int kW = 820, kH = 616;  // the scanner's frame
  constexpr std::size_t kLuma = std::size_t(kW) * kH, kChroma = 2 * std::size_t(410) * 308;
  std::thread writer([&] {
    const int fd = ::open(fifo.c_str(), O_WRONLY | O_CLOEXEC);
    auto put = [fd](const void* p, std::size_t n) {
      const char* c = static_cast<const char*>(p);
      while (n > 0) {
        const ssize_t w = ::write(fd, c, n);
        if (w <= 0) return;
        c += w;
        n -= std::size_t(w);
      }
    };
    const std::string header = "YUV4MPEG2 W820 H616 F30:1 Ip A1:1 C420jpeg\n";
    put(header.data(), header.size());
    std::vector<std::uint8_t> frame(kLuma + kChroma);
    for (std::size_t i = 0; i < frame.size(); ++i) frame[i] = std::uint8_t(i * 13);
    for (int k = 0; k < 60; ++k) {
      if (k == 20) put("NOT A HEADER\n", 13);
      if (k == 30) {
        const std::string small = "YUV4MPEG2 W64 H48 Cmono\nFRAME\n" + std::string(64 * 48, 'x');
        put(small.data(), small.size());
        put(header.data(), header.size());
      }
      put("FRAME\n", 6);
      put(frame.data(), frame.size() / 2);
      std::this_thread::sleep_for(std::chrono::milliseconds(1));
      put(frame.data() + frame.size() / 2, frame.size() - frame.size() / 2);
    }
    put("FRAME\n", 6);
    put(frame.data(), 1000);  // torn by the writer's exit
    ::close(fd);
  });
  Y4mPipeSource src(fifo, kW, kH, /*reconnect_s=*/0.2);
  std::vector<std::uint8_t> img(kLuma);
  FrameInfo info;
  int results[4] = {0, 0, 0, 0};
  const std::uint64_t before = g_steady_allocations.load();
  echosight::alloc_probe::tls_steady_stage = true;
  FrameSource::ReadResult r;
  do {
    r = src.read(img.data(), &info);
    ++results[int(r)];
  } while (r != FrameSource::ReadResult::kEnd);
  echosight::alloc_probe::tls_steady_stage = false;
  const std::uint64_t during = g_steady_allocations.load() - before;
  writer.join();
  EXPECT_EQ(results[int(FrameSource::ReadResult::kFrame)] +
                results[int(FrameSource::ReadResult::kRejected)],
            60 + 2)
      << "60 frames (used or stale), the bad header, the small frame";
  EXPECT_EQ(during, 0u) << "heap allocations in Y4mPipeSource::read";
}

// The checkpoint writer (issue #24): a snapshot of the whole map written as map.ply, cloud.ply
// and cloud.pcd through its staging buffer and the POSIX calls of AtomicFile, on its own
// thread while the scan runs: nothing on the heap, twice (the second time replaces the files).
// Both cluster cues on (size and persistence: every voxel hit in frames 1 and 3).
TEST(NoAllocation, CheckpointWriterStepAllocatesNothing) {
  VoxelHash hash(1 << 16, 0.001, 0.75);
  for (std::uint32_t frame : {1u, 3u})
    for (int i = 0; i < 30000; ++i)
      (void)hash.insert(0.001f * float(i % 200), 0.001f * float(i / 200 % 200),
                        0.001f * float(i / 40000), 10, frame);
  ASSERT_EQ(hash.size(), 30000u);
  VoxelSnapshotExchange exchange(hash.max_voxels(), true, 1);
  struct Upstream final : Stage {
    Upstream() : Stage("upstream") {}
    Step step() noexcept override { return Step::kIdle; }
  } up;
  const std::string dir = std::filesystem::temp_directory_path() / "es_alloc_checkpoint";
  std::filesystem::create_directories(dir);
  CheckpointWriter w(dir, 1e-6, &exchange, &hash, &up,
                     ClusterCue{.min_cluster = 5, .min_persistent = 20, .persistent_frames = 2});
  const std::uint64_t before = g_steady_allocations.load();
  for (std::uint64_t i = 1; i <= 2; ++i) {
    echosight::alloc_probe::tls_steady_stage = true;
    while (!exchange.pending()) (void)w.step();  // the period, then the request
    (void)exchange.serve(hash, i);
    (void)w.step();  // the write
    echosight::alloc_probe::tls_steady_stage = false;
  }
  EXPECT_EQ(g_steady_allocations.load() - before, 0u);
  EXPECT_EQ(w.written(), 2u) << w.error();
  EXPECT_EQ(w.last_voxels(), 30000u);
}

// Issue #24: the session recorder's step (frames, poses, points, a scene, the status, a chunk
// compressed with zstd and written every step) allocates nothing; nor do the grabber's and the
// pose reader's hand-overs to it (the record taps are plain rings).
TEST(NoAllocation, RecorderStepAllocatesNothing) {
  const std::string path =
      (std::filesystem::temp_directory_path() / "es_alloc_recorder.mcap").string();
  mcap::McapWriterOptions o;
  o.chunk_bytes = 1u << 20;
  o.sync = true;
  mcap::McapWriter writer(path, o);
  FrameRecordTap frames(4, 64, 48, false);
  PoseRecordTap poses(64, false);
  SpscRing<PointBatchMsg> points(4);
  VoxelHash hash(1 << 12, 0.001, 0.75);
  for (int i = 0; i < 500; ++i) (void)hash.insert(0.001f * float(i), 0.f, 0.f, 10, 1);
  VoxelSnapshotExchange scenes(hash.max_voxels(), false, 1);
  LatestValue<PipelineStatusMsg> status;
  struct Upstream final : Stage {
    Upstream() : Stage("upstream") {}
    Step step() noexcept override { return Step::kIdle; }
  } up;
  RecordParams p;
  p.flush_s = 1e-9;  // a chunk every step
  p.scene_period_s = 1e-9;
  p.status_period_s = 1e-9;
  RecorderInputs in;
  in.frames = &frames;
  in.poses = &poses;
  in.points = &points;
  in.scenes = &scenes;
  in.status = &status;
  in.upstream = &up;
  in.width = 64;
  in.height = 48;
  RecorderStage rec(&writer, p, in);
  const std::uint64_t before = g_steady_allocations.load();
  for (std::uint64_t i = 1; i <= 20; ++i) {
    echosight::alloc_probe::tls_steady_stage = true;
    std::uint32_t* copy = frames.copies.free_ring().front();
    ASSERT_NE(copy, nullptr);
    FrameMsg* f = frames.ring.claim();
    f->seq = i;
    f->t_capture_ns = static_cast<TimeNs>(i) * 16'000'000;
    f->slot = *copy;
    f->width = 64;
    f->height = 48;
    frames.copies.free_ring().pop();
    frames.ring.publish();
    PoseSample ps;
    ps.t_sample_ns = static_cast<TimeNs>(i) * 8'000'000;
    (void)poses.ring.try_push(ps);
    PointBatchMsg* b = points.claim();
    b->header.count = 100;
    points.publish();
    PipelineStatusMsg& s = status.buffer();
    s.sample = i;
    s.stage_count = 1;
    s.stages[0].name = "grabber";
    status.publish();
    (void)rec.step();
    if (scenes.pending()) (void)scenes.serve(hash, i);
    (void)rec.step();
    echosight::alloc_probe::tls_steady_stage = false;
  }
  EXPECT_EQ(g_steady_allocations.load() - before, 0u);
  EXPECT_EQ(rec.frames(), 20u);
  EXPECT_EQ(rec.poses(), 20u);
  EXPECT_EQ(rec.point_batches(), 20u);
  EXPECT_GE(rec.scenes(), 5u);
  EXPECT_GE(rec.statuses(), 10u);
  EXPECT_GE(writer.chunks(), 10u);
  EXPECT_EQ(rec.dropped(), 0u) << writer.error();
  EXPECT_TRUE(writer.close());
}

// Issue #24 item 5: the OpenIGTLink server's step (accepting, IMAGE and TRANSFORM packed by
// libopenigtlink in place, POLYDATA by IgtlPointsPacker, the sends) allocates nothing.
TEST(NoAllocation, IgtlServerStepAllocatesNothing) {
  IgtlParams p;
  p.bind = "127.0.0.1";
  p.port = 0;
  p.image_rate_hz = 1000;
  p.cloud_period_s = 1e-9;
  p.client_buffer_mib = 4;
  FrameRecordTap frames(4, 64, 48, false);
  SpscRing<PointBatchMsg> points(4);
  VoxelHash hash(1 << 12, 0.001, 0.75);
  for (int i = 0; i < 500; ++i) (void)hash.insert(0.001f * float(i), 0.f, 0.f, 10, 1);
  VoxelSnapshotExchange scenes(hash.max_voxels(), false, 1);
  struct Upstream final : Stage {
    Upstream() : Stage("upstream") {}
    Step step() noexcept override { return Step::kIdle; }
  } up;
  IgtlInputs in;
  in.frames = &frames;
  in.points = &points;
  in.scenes = &scenes;
  in.upstream = &up;
  in.width = 64;
  in.height = 48;
  IgtlServerStage server(p, in);
  const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_port = htons(static_cast<std::uint16_t>(server.port()));
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  ASSERT_EQ(::connect(fd, reinterpret_cast<sockaddr*>(&a), sizeof a), 0);
  (void)server.step();  // accepts
  ASSERT_EQ(server.clients().connected(), 1);
  std::vector<std::uint8_t> sink(1 << 20);
  std::uint64_t received = 0;
  const std::uint64_t before = g_steady_allocations.load();
  for (std::uint64_t i = 1; i <= 20; ++i) {
    echosight::alloc_probe::tls_steady_stage = true;
    std::uint32_t* copy = frames.copies.free_ring().front();
    ASSERT_NE(copy, nullptr);
    FrameMsg* f = frames.ring.claim();
    f->seq = i;
    f->slot = *copy;
    frames.copies.free_ring().pop();
    frames.ring.publish();
    PointBatchMsg* b = points.claim();
    b->header.frame_seq = i;
    b->header.t_capture_ns = static_cast<TimeNs>(i) * 16'000'000;
    b->header.count = 10;
    points.publish();
    (void)server.step();
    if (scenes.pending()) (void)scenes.serve(hash, i);
    (void)server.step();
    echosight::alloc_probe::tls_steady_stage = false;
    for (ssize_t n; (n = ::recv(fd, sink.data(), sink.size(), MSG_DONTWAIT)) > 0;)
      received += static_cast<std::uint64_t>(n);
    std::this_thread::sleep_for(std::chrono::microseconds(1100));  // an image is due again
  }
  EXPECT_EQ(g_steady_allocations.load() - before, 0u);
  EXPECT_EQ(server.transforms_sent(), 20u);
  EXPECT_GE(server.images_sent(), 10u);
  EXPECT_GE(server.clouds_sent(), 5u);
  EXPECT_GT(received, 10u * 64u * 48u);
  ::close(fd);
}
