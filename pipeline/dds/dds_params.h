#pragma once
// DdsPublisherParams: the DDS publisher's settings ([dds], docs/config.md). Params only:
// config/'s [dds] table is these fields (Config::Dds derives from it), filled from TOML without
// seeing the publisher; segmentation_points is set by the application (DdsOutput) from
// [inference].
#include <cstddef>
#include <string>

namespace echosight::dds {

struct DdsPublisherParams {
  int domain_id = 0;
  double scene_rate_hz = 1.0;  // 0: no periodic scene (only the final one)
  double status_rate_hz = 1.0;
  int frame_points_history = 64;  // writer history (KEEP_LAST depth) of per-frame batches
  int tap_depth = 64;             // ring from the voxel hash stage, batches
  bool frame_trace = false;       // rt/echosight/frame_trace after each batch
  bool security = false;          // DDS Security with the identity below (dds_security.h)
  std::string security_dir, security_identity = "daemon";
  std::size_t segmentation_points = 0;  // room of the segmentation topic's sample (0: none)
};

}  // namespace echosight::dds
