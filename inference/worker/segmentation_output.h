#pragma once
// SegmentationOutput: what echosightd adds to a Pipeline when inference.enabled: the budgeted
// segmentation worker on its own thread ([threads.segmentation]), fed by its own snapshot
// exchange of the voxel hash stage, with the object completer when
// inference.completion.enabled. Construct after the Pipeline (and the DDS output, whose
// publisher is the sink) and before start(); keep it alive until the pipeline is joined.
#include <memory>
#include <string>

#include "inference/worker/segmentation_worker.h"
#include "pipeline/graph/pipeline.h"

namespace echosight::seg {

class SegmentationOutput {
 public:
  // Throws std::runtime_error naming the weight file (and its key) and why it was refused.
  SegmentationOutput(const Config& config, Pipeline* pipeline, SegmentationSink* sink);
  const SegmentationWorker& worker() const { return *worker_; }
  SegmentationWorker& worker() { return *worker_; }
  // The "inference" object of summary.json (docs/file-formats.md).
  std::string summary_json_fields() const;

 private:
  std::unique_ptr<completion::ObjectCompleter> make_completer(
      const Config::Inference::Completion& c);
  std::unique_ptr<SegmentationWorker> worker_;
  std::string weights_;
  int rotations_;  // [inference] rotations, for summary.json
};

}  // namespace echosight::seg
