#include "pipeline/echo/echo_filter_params.h"

#include <cmath>

#include "pipeline/messages/echo_batch_msg.h"

namespace echosight {

std::string EchoFilterParams::validate() const {
  if (beams < 1 || beams > kMaxBeams)
    return "echo.beams must be in [1, " + std::to_string(kMaxBeams) + "]";
  if (samples < 8 || samples > 8192) return "echo.samples must be in [8, 8192]";
  if (smooth_window < 1 || smooth_window > 31) return "echo.smooth_window must be in [1, 31]";
  if (!(mm_per_px > 0)) return "echo range scale (mm per pixel) must be positive";
  if (!(threshold_abs >= 0 && threshold_abs <= 255))
    return "echo.threshold_abs must be in [0, 255]";
  if (!(noise_k >= 0)) return "echo.noise_k must be >= 0";
  if (min_run < 1 || min_run > samples) return "echo.min_run must be in [1, echo.samples]";
  if (!(blank_near_mm >= 0)) return "echo.blank_near_mm must be >= 0";
  if (!std::isfinite(tgc_db_per_cm)) return "echo.tgc_db_per_cm must be finite";
  if (noise_stride_beams < 1 || noise_stride_samples < 1) return "echo noise strides must be >= 1";
  if (!(look_past_grey >= 0 && look_past_grey <= 255))
    return "echo.look_past_grey must be in [0, 255]";
  if (look_past_max < 1 || look_past_max > 16) return "echo.look_past_max must be in [1, 16]";
  return {};
}

}  // namespace echosight
