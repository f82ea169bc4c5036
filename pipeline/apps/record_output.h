#pragma once
// RecordOutput: what echosightd adds to a Pipeline for `--record FILE.mcap` / [record] path:
// the MCAP writer, the run's config as an attachment ("config.toml", the file's text) with a
// metadata record ("echosight.session": where the config was, the sources, what was resumed),
// the record taps on the grabber and pose reader, a points tap, a scene exchange, a status feed
// and the recorder stage on its own thread ([threads.recorder]). Construct after the Pipeline
// and before start(); close() after join().
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "pipeline/graph/pipeline.h"
#include "pipeline/mcap/mcap_writer.h"
#include "pipeline/record/recorder_stage.h"

namespace echosight {

class RecordOutput {
 public:
  // Throws std::runtime_error when the file cannot be created (naming it).
  RecordOutput(const Config& config, const std::string& config_path,
               const std::vector<std::pair<std::string, std::string>>& session, Pipeline* pipeline);
  // Writes the summary and footer (main thread, after the pipeline is joined). False when the
  // recording failed (error() says why); the file is readable up to its last complete chunk.
  bool close();
  const RecorderStage& recorder() const { return *stage_; }
  const char* error() const;
  // summary.json "record" object (docs/file-formats.md).
  std::string summary_json() const;

 private:
  std::string path_;
  std::unique_ptr<mcap::McapWriter> writer_;
  std::unique_ptr<RecorderStage> stage_;
  bool closed_ok_ = false, closed_ = false;
};

// `echosightd --replay FILE.mcap`: the recording's config (its attachment, paths resolved
// against the folder the config was in) with both sources set to the recording. Returns the
// config's errors, if any; *said gets what the session's metadata tells (sources, resumed map).
ConfigResult replay_config(const std::string& mcap_path, std::string* said);

}  // namespace echosight
