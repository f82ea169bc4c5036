#include "pipeline/apps/segmentation_output.h"

#include <cinttypes>
#include <cstdio>
#include <stdexcept>

#include "inference/completion/mvpcc_kernel.h"

namespace echosight::seg {

std::unique_ptr<completion::ObjectCompleter> SegmentationOutput::make_completer(
    const Config::Inference::Completion& c) {
  if (!c.enabled) return nullptr;
  const WeightLoad w = read_weight_file(c.weights);
  if (!w.error.empty())
    throw std::runtime_error("inference.completion.weights " + c.weights + ": " + w.error);
  std::string error;
  std::unique_ptr<completion::MvpccKernel> kernel = completion::MvpccKernel::load(w.file, &error);
  if (!kernel) throw std::runtime_error("inference.completion.weights " + c.weights + ": " + error);
  completion::BackProjectOptions b;
  b.erosion = static_cast<int>(c.erosion);
  b.sor_k = static_cast<int>(c.sor_k);
  b.sor_sigma = static_cast<float>(c.sor_sigma);
  b.on_ray = c.on_ray;
  b.view_consistency = c.view_consistency;
  b.keep_input = c.keep_input;
  completion::SymmetryOptions s;
  s.enabled = c.symmetry;
  s.gap = static_cast<float>(c.symmetry_gap);
  return std::make_unique<completion::ObjectCompleter>(
      std::move(kernel), static_cast<std::size_t>(c.max_input_points), b, s);
}

SegmentationOutput::SegmentationOutput(const Config& config, Pipeline* pipeline, bool publish)
    : weights_(config.inference.weights), rotations_(static_cast<int>(config.inference.rotations)) {
  const Config::Inference& c = config.inference;
  const WeightLoad w = read_weight_file(c.weights);
  if (!w.error.empty()) throw std::runtime_error("inference.weights " + c.weights + ": " + w.error);
  std::string error;
  std::unique_ptr<PointNetKernel> kernel = PointNetKernel::load(w.file, &error);
  if (!kernel) throw std::runtime_error("inference.weights " + c.weights + ": " + error);
  kernel->set_rotations(static_cast<int>(c.rotations));
  std::unique_ptr<completion::ObjectCompleter> completer = make_completer(c.completion);
  const auto max_region = static_cast<std::size_t>(c.max_region_points);
  const std::size_t max_completed = completer ? completer->max_output() : 0;
  if (publish) results_ = std::make_unique<InferenceResults>(max_region, max_completed);
  latest_ = std::make_unique<LatestResults>(max_region, max_completed);
  sinks_ = std::make_unique<SinkTee>(results_.get(), latest_.get());
  Config::Inference params = c;
  params.clusters = cluster_cue(config.voxel.occupancy);
  worker_ = std::make_unique<SegmentationWorker>(
      params, std::move(kernel), pipeline->add_snapshot_exchange(), &pipeline->hash_stage(),
      &pipeline->hash(), sinks_.get(), std::move(completer));
  worker_->attach_commands(&commands_);
  pipeline->add_stage(worker_.get(), config.thread("segmentation"));
  pipeline->add_summary_section("inference", [this] { return summary_json_fields(); });
}

bool SegmentationOutput::set_budget_s(double s) {
  return commands_.try_push(WorkerCommand{WorkerCommand::Kind::kSetBudget, s});
}

std::string SegmentationOutput::summary_json_fields() const {
  const SegmentationWorker& w = *worker_;
  const LatencyHistogram& h = w.counters().service;
  char buf[1024], completion[384] = "null";
  if (w.completes())
    std::snprintf(completion, sizeof completion,
                  "{\"completions\": %" PRIu64 ", \"skipped\": %" PRIu64
                  ", \"budget_misses\": %" PRIu64 ", \"last_points\": %" PRIu64
                  ", \"last_ms\": %.4f, \"budget_s\": %.6g}",
                  w.completions(), w.completions_skipped(), w.completion_budget_misses(),
                  w.completed_points(), w.completion_s() * 1e3, w.params().completion.budget_s);
  std::snprintf(buf, sizeof buf,
                "{\"cycles\": %" PRIu64 ", \"published\": %" PRIu64 ", \"budget_misses\": %" PRIu64
                ", \"regions_too_small\": %" PRIu64 ", \"regions_truncated\": %" PRIu64
                ", \"last_object_points\": %" PRIu64
                ", \"rotations\": %d"
                ", \"budget_s\": %.6g, \"cycle_p50_ms\": %.4f, \"cycle_p99_ms\": %.4f"
                ", \"cycle_max_ms\": %.4f, \"completion\": %s}",
                w.cycles(), w.published(), w.budget_misses(), w.regions_too_small(),
                w.regions_truncated(), w.object_points(), rotations_, w.params().budget_s,
                h.percentile_ns(0.5) / 1e6, h.percentile_ns(0.99) / 1e6, h.max_ns() / 1e6,
                completion);
  return buf;
}

}  // namespace echosight::seg
