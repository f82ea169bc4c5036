#pragma once
// DdsOutput: what echosightd adds to a Pipeline when dds.enabled: the publisher stage on its
// own thread ([threads.dds_publisher]), wired to the graph through a points tap, a snapshot
// exchange and a status feed (the publisher itself never sees the Pipeline). Construct after
// the Pipeline and before start(); keep it alive until the pipeline is joined.
#include <memory>

#include "pipeline/dds/dds_publisher_stage.h"
#include "pipeline/graph/pipeline.h"

namespace echosight::dds {

class DdsOutput {
 public:
  // Throws std::runtime_error when DDS cannot start (bad domain, security files missing).
  DdsOutput(const Config& config, Pipeline* pipeline);
  const DdsPublisherStage& publisher() const { return *publisher_; }
  DdsPublisherStage& publisher() { return *publisher_; }
  // A few lines for summary.json ("dds" object; docs/file-formats.md).
  std::string summary_json_fields() const;

 private:
  Pipeline* pipeline_;
  std::unique_ptr<DdsPublisherStage> publisher_;
};

}  // namespace echosight::dds
