#include "pipeline/apps/dds_output.h"

#include <chrono>
#include <cinttypes>
#include <cstdio>
#include <thread>

namespace echosight::dds {

DdsOutput::DdsOutput(const Config& config, Pipeline* pipeline) : pipeline_(pipeline) {
  DdsPublisherParams p = config.dds;  // the [dds] table is the publisher's params
  if (config.inference.enabled)
    p.segmentation_points = static_cast<std::size_t>(config.inference.max_region_points);
  DdsPublisherInputs in;
  in.tap = pipeline->add_points_tap(static_cast<std::size_t>(p.tap_depth));
  in.exchange = pipeline->add_snapshot_exchange();
  in.status = pipeline->add_status_feed();
  in.upstream = &pipeline->hash_stage();
  in.final_map = &pipeline->hash();
  in.probe_to_flange = config.probe_to_flange;
  in.clusters = cluster_cue(config.voxel.occupancy);
  publisher_ = std::make_unique<DdsPublisherStage>(p, in);
  pipeline->add_stage(publisher_.get(), config.thread("dds_publisher"));
  // Before the pipeline starts, so nothing is published yet: a scan that must reach the
  // glasses from its first frame can wait for them here (volatile topics keep no history).
  const TimeNs deadline = monotonic_ns() + ns_from_seconds(config.dds.match_wait_s);
  while (publisher_->frame_readers() == 0 && monotonic_ns() < deadline)
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
}

std::string DdsOutput::summary_json_fields() const {
  char buf[256];
  std::snprintf(buf, sizeof buf,
                "{\"batches_published\": %" PRIu64 ", \"batches_skipped\": %" PRIu64
                ", \"scenes_published\": %" PRIu64 ", \"status_published\": %" PRIu64
                ", \"segmentations_published\": %" PRIu64 ", \"completions_published\": %" PRIu64
                ", \"write_errors\": %" PRIu64 "}",
                publisher_->batches_published(), pipeline_->hash_stage().tap_full(),
                publisher_->scenes_published(), publisher_->status_published(),
                publisher_->segmentations_published(), publisher_->completions_published(),
                publisher_->write_errors());
  return buf;
}

}  // namespace echosight::dds
