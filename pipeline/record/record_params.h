#pragma once
// RecordParams: the `[record]` table (docs/config.md): the session recording, off unless a
// path is given (`echosightd --record FILE.mcap` sets it).
#include <string>

namespace echosight {

struct RecordParams {
  std::string path;                  // the .mcap file; "" = no recording
  std::string compression = "zstd";  // "zstd" or "none"
  int zstd_level = 1;                // 1..19; 1 keeps the recorder's CPU share small
  double chunk_mib = 4.0;            // a chunk's size before compression
  double flush_s = 1.0;              // a chunk is closed at least this often: what a crash loses
  bool sync = true;                  // fdatasync each chunk (power-cut safe)
  bool frames = true;                // the raw fan images (sensor_msgs/Image mono8)
  bool points = true;                // each frame's echo points (PointCloud2)
  double scene_period_s = 1.0;       // a scene snapshot this often; 0 = none
  double status_period_s = 1.0;      // the status report this often; 0 = none
  int frame_buffers = 32;            // frame copies waiting for the recorder
  int pose_buffers = 4096;           // poses waiting for the recorder
  int point_buffers = 64;            // per-frame point batches waiting for the recorder
  int can_buffers = 8192;            // CAN frames waiting for the recorder (a CAN pose source)
};

}  // namespace echosight
