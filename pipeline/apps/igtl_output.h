#pragma once
// IgtlOutput: what echosightd adds to a Pipeline with `[igtl] enabled` (or --igtl-port): the
// OpenIGTLink server stage on its own thread ([threads.igtl]), fed by a frame view tap, a
// points tap and a snapshot exchange (pipeline/igtl/igtl_server_stage.h). Construct after the
// Pipeline and before start().
#include <memory>
#include <string>

#include "pipeline/graph/pipeline.h"
#include "pipeline/igtl/igtl_server_stage.h"

namespace echosight {

class IgtlOutput {
 public:
  // Throws std::runtime_error when the port cannot be bound (naming the address).
  IgtlOutput(const Config& config, Pipeline* pipeline);
  const IgtlServerStage& server() const { return *server_; }
  // summary.json "igtl" object (docs/file-formats.md).
  std::string summary_json() const;

 private:
  std::unique_ptr<IgtlServerStage> server_;
};

}  // namespace echosight
