#include "pipeline/stages/sync_params.h"

#include <cmath>

namespace echosight {

std::string SyncParams::validate() const {
  if (!std::isfinite(time_offset_s) || std::fabs(time_offset_s) > 10.0)
    return "sync.time_offset_s must be finite and within +-10 s";
  if (!(max_gap_s > 0 && max_gap_s <= 10.0)) return "sync.max_gap_s must be in (0, 10]";
  if (!(max_wait_s >= 0 && max_wait_s <= 10.0)) return "sync.max_wait_s must be in [0, 10]";
  if (overload_backlog < 0) return "sync.overload_backlog must be >= 0";
  if (history < 2 || history > 1 << 20) return "sync.history must be in [2, 1048576]";
  return {};
}

}  // namespace echosight
