#pragma once
// SegmentationOutput: what echosightd adds to a Pipeline when inference.enabled: the budgeted
// segmentation worker on its own thread ([threads.segmentation]), fed by its own snapshot
// exchange of the voxel hash stage, with the object completer when
// inference.completion.enabled. With `publish`, its results go into an InferenceResults link
// (preallocated slots) that the DDS publisher attaches to and writes from its own thread; they
// also go into a LatestResults record, which the run's output files read once the pipeline has
// been joined (object.ply, object_completed.ply, objects.json, cloud.ply's labels).
// Construct after the Pipeline and before start(); keep it alive until the pipeline is joined.
#include <memory>
#include <string>

#include "inference/worker/segmentation_worker.h"
#include "pipeline/graph/pipeline.h"
#include "pipeline/messages/inference_results.h"
#include "pipeline/messages/latest_results.h"

namespace echosight::seg {

class SegmentationOutput {
 public:
  // Throws std::runtime_error naming the weight file (and its key) and why it was refused.
  SegmentationOutput(const Config& config, Pipeline* pipeline, bool publish);
  // The worker -> publisher link (null without `publish`).
  InferenceResults* results() { return results_.get(); }
  // The newest results, for the files written at the end (read only after the join).
  const LatestResults& latest() const { return *latest_; }
  // Main thread: a new budget for the worker's next cycle (a command on its ring). False when
  // the ring is full (four commands not yet taken).
  bool set_budget_s(double s);
  const SegmentationWorker& worker() const { return *worker_; }
  SegmentationWorker& worker() { return *worker_; }
  // The "inference" object of summary.json (docs/file-formats.md).
  std::string summary_json_fields() const;

 private:
  std::unique_ptr<completion::ObjectCompleter> make_completer(
      const Config::Inference::Completion& c);
  std::unique_ptr<InferenceResults> results_;
  std::unique_ptr<LatestResults> latest_;
  std::unique_ptr<SinkTee> sinks_;
  SpscRing<WorkerCommand> commands_{4};
  std::unique_ptr<SegmentationWorker> worker_;
  std::string weights_;
  int rotations_;  // [inference] rotations, for summary.json
};

}  // namespace echosight::seg
