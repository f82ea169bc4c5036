#include "pipeline/apps/igtl_output.h"

#include <cinttypes>
#include <cstdio>

namespace echosight {

IgtlOutput::IgtlOutput(const Config& config, Pipeline* pipeline) {
  const IgtlParams& p = config.igtl;
  IgtlInputs in;
  if (p.image_rate_hz > 0)
    in.frames = pipeline->add_frame_view_tap(static_cast<std::uint32_t>(p.frame_buffers));
  in.points = pipeline->add_points_tap(64);
  if (p.cloud_period_s > 0) in.scenes = pipeline->add_snapshot_exchange(false, 1);
  in.upstream = &pipeline->hash_stage();
  in.probe_to_flange = Eigen::Affine3d(config.probe_to_flange.matrix());
  in.image_to_flange = in.probe_to_flange * config.image_to_probe;
  in.width = config.fan.image_width;
  in.height = config.fan.image_height;
  server_ = std::make_unique<IgtlServerStage>(p, in);
  pipeline->add_stage(server_.get(), config.thread("igtl"));
  pipeline->add_summary_section("igtl", [this] { return summary_json(); });
}

std::string IgtlOutput::summary_json() const {
  const IgtlClients& c = server_->clients();
  char buf[512];
  std::snprintf(buf, sizeof buf,
                "{\"port\": %d, \"clients_accepted\": %" PRIu64 ", \"clients_refused\": %" PRIu64
                ", \"clients_dropped_stalled\": %" PRIu64 ", \"clients_dropped_garbage\": %" PRIu64
                ", \"clients_closed\": %" PRIu64 ", \"images_sent\": %" PRIu64
                ", \"transforms_sent\": %" PRIu64 ", \"clouds_sent\": %" PRIu64
                ", \"bytes_sent\": %" PRIu64 "}",
                server_->port(), c.accepted(), c.refused(), c.dropped_stalled(),
                c.dropped_garbage(), c.closed(), server_->images_sent(), server_->transforms_sent(),
                server_->clouds_sent(), c.bytes_sent());
  return buf;
}

}  // namespace echosight
