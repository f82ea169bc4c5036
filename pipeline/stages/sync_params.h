#pragma once
// SyncParams: the synchronizer's settings ([sync], docs/config.md). Params only: config/ fills
// it from TOML without seeing the stage.
#include <string>

namespace echosight {

struct SyncParams {
  double time_offset_s = 0.0;  // added to frame capture times to get pose-clock times
  double max_gap_s = 0.05;     // bracketing poses may be at most this far apart
  double max_wait_s = 0.25;    // how long a frame waits for its later bracketing pose
  int overload_backlog = 6;    // live frame sources: drop oldest beyond this backlog; 0 = off
  int history = 512;           // poses kept for interpolation
  std::string validate() const;
};

}  // namespace echosight
