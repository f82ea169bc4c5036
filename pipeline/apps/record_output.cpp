#include "pipeline/apps/record_output.h"

#include <cinttypes>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <stdexcept>

#include "pipeline/mcap/mcap_reader.h"

namespace echosight {

namespace {

std::string file_text(const std::string& path) {
  if (path.empty()) return "";
  std::ifstream f(path, std::ios::binary);
  std::stringstream s;
  s << f.rdbuf();
  return s.str();
}

mcap::McapWriterOptions writer_options(const Config& c) {
  mcap::McapWriterOptions o;
  o.compression = c.record.compression == "none" ? "" : "zstd";
  o.zstd_level = c.record.zstd_level;
  // Room for two frames at least (a scene larger than half a chunk is thinned to fit).
  const std::size_t frame =
      static_cast<std::size_t>(c.fan.image_width) * static_cast<std::size_t>(c.fan.image_height) +
      256;
  o.chunk_bytes = std::max(
      {static_cast<std::size_t>(c.record.chunk_mib * 1048576.0), 2 * frame, std::size_t{1} << 20});
  o.sync = c.record.sync;
  o.library = "echosight";
  return o;
}

}  // namespace

RecordOutput::RecordOutput(const Config& config, const std::string& config_path,
                           const std::vector<std::pair<std::string, std::string>>& session,
                           Pipeline* pipeline)
    : path_(config.record.path) {
  writer_ = std::make_unique<mcap::McapWriter>(path_, writer_options(config));
  const auto now = static_cast<std::uint64_t>(monotonic_ns());
  writer_->add_attachment("config.toml", "application/toml", file_text(config_path), now);
  writer_->add_metadata("echosight.session", session);
  const RecordParams& p = config.record;
  RecorderInputs in;
  if (p.frames)
    in.frames = pipeline->add_frame_record_tap(static_cast<std::uint32_t>(p.frame_buffers));
  in.poses = pipeline->add_pose_record_tap(static_cast<std::size_t>(p.pose_buffers));
  in.can = pipeline->add_can_record_tap(static_cast<std::size_t>(p.can_buffers));
  if (p.points) {
    in.points = pipeline->add_points_tap(static_cast<std::size_t>(p.point_buffers));
    in.points_missed = pipeline->hash_stage().tap_misses(in.points);
  }
  if (p.scene_period_s > 0) in.scenes = pipeline->add_snapshot_exchange(false, 1);
  if (p.status_period_s > 0) in.status = pipeline->add_status_feed();
  in.upstream = &pipeline->hash_stage();
  in.width = config.fan.image_width;
  in.height = config.fan.image_height;
  stage_ = std::make_unique<RecorderStage>(writer_.get(), p, in);
  pipeline->add_stage(stage_.get(), config.thread("recorder"));
  pipeline->add_summary_section("record", [this] { return summary_json(); });
}

bool RecordOutput::close() {
  if (!closed_) {
    closed_ = true;
    closed_ok_ = writer_->close();
  }
  return closed_ok_;
}

const char* RecordOutput::error() const { return writer_->error(); }

std::string RecordOutput::summary_json() const {
  const RecorderStage& r = *stage_;
  char buf[1024];
  std::snprintf(buf, sizeof buf,
                "{\"path\": \"%s\", \"frames\": %" PRIu64 ", \"poses\": %" PRIu64
                ", \"can_frames\": %" PRIu64 ", \"point_batches\": %" PRIu64
                ", \"scenes\": %" PRIu64 ", \"status\": %" PRIu64 ", \"messages\": %" PRIu64
                ", \"chunks\": %" PRIu64 ", \"bytes\": %" PRIu64 ", \"dropped\": %" PRIu64
                ", \"failed\": %s, \"error\": \"%s\"}",
                path_.c_str(), r.frames(), r.poses(), r.can_frames(), r.point_batches(), r.scenes(),
                r.statuses(), writer_->messages(), writer_->chunks(), writer_->bytes(), r.dropped(),
                writer_->failed() ? "true" : "false", writer_->error());
  return buf;
}

ConfigResult replay_config(const std::string& mcap_path, std::string* said) {
  mcap::McapReader reader(mcap_path);  // throws if not MCAP
  reader.scan_header_records("/echosight/frames");
  std::string text, dir;
  bool found = false;
  for (const auto& a : reader.attachments())
    if (a.name == "config.toml") {
      text = a.data;
      found = true;
    }
  ConfigResult r;
  if (!found) {
    r.errors.push_back(mcap_path + ": no config.toml attachment (not an echosightd recording?)");
    return r;
  }
  said->clear();
  for (const auto& m : reader.metadata())
    if (m.name == "echosight.session")
      for (const auto& [k, v] : m.entries) {
        if (k == "config_dir") dir = v;
        if (!v.empty()) *said += (said->empty() ? "" : ", ") + k + " = " + v;
      }
  r = load_config_text(text, mcap_path + ":config.toml", dir);
  if (!r.errors.empty()) return r;
  r.config.frames.source = "mcap";
  r.config.frames.path = mcap_path;
  r.config.poses.source = "mcap";
  r.config.poses.path = mcap_path;
  r.config.record.path.clear();  // a replay does not record itself over its input
  return r;
}

}  // namespace echosight
