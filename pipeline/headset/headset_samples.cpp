#include "pipeline/headset/headset_samples.h"

#include <cmath>

#include "pipeline/dds/wall_clock.h"

namespace echosight::headset {

Eigen::Isometry3d pose_from(const geometry_msgs_msg_dds__Pose_& p) {
  Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
  const Eigen::Quaterniond q(p.orientation.w, p.orientation.x, p.orientation.y, p.orientation.z);
  const double n = q.norm();
  if (std::isfinite(n) && n > 1e-12) t.linear() = q.normalized().toRotationMatrix();
  t.translation() = Eigen::Vector3d(p.position.x, p.position.y, p.position.z);
  return t;
}

namespace {

void put_number(std::FILE* f, const char* key, double v, const char* fmt) {
  std::fprintf(f, ", \"%s\": ", key);
  if (std::isfinite(v))
    std::fprintf(f, fmt, v);
  else
    std::fputs("null", f);
}

void put_json_string(std::FILE* f, const char* s) {
  std::fputc('"', f);
  for (const unsigned char* c = reinterpret_cast<const unsigned char*>(s ? s : ""); *c; ++c) {
    if (*c == '"' || *c == '\\')
      std::fprintf(f, "\\%c", *c);
    else if (*c < 0x20 || *c == 0x7f)
      std::fprintf(f, "\\u%04x", *c);
    else
      std::fputc(*c, f);
  }
  std::fputc('"', f);
}

}  // namespace

void write_status_line(std::FILE* f, const echosight_msg_dds__PipelineStatus_& s) {
  std::fprintf(
      f,
      "{\"t_receive_ns\": %lld, \"stamp_ns\": %lld, \"frames_in\": %llu, "
      "\"frames_used\": %llu, \"frames_dropped\": %llu, \"points_inserted\": %llu, "
      "\"voxels\": %llu, \"batches_published\": %llu, \"batches_not_published\": %llu",
      static_cast<long long>(dds::realtime_ns()),
      static_cast<long long>(dds::from_ros_time(s.header.stamp)),
      static_cast<unsigned long long>(s.frames_in), static_cast<unsigned long long>(s.frames_used),
      static_cast<unsigned long long>(s.frames_dropped),
      static_cast<unsigned long long>(s.points_inserted), static_cast<unsigned long long>(s.voxels),
      static_cast<unsigned long long>(s.batches_published),
      static_cast<unsigned long long>(s.batches_not_published));
  put_number(f, "end_to_end_p99_us", s.end_to_end_p99_us, "%.1f");
  put_number(f, "end_to_end_max_us", s.end_to_end_max_us, "%.1f");
  put_number(f, "inference_budget_used", s.inference_budget_used, "%.4f");
  std::fputs(", \"counters\": {", f);
  for (std::uint32_t i = 0; i < s.counters._length; ++i) {
    if (i) std::fputs(", ", f);
    put_json_string(f, s.counters._buffer[i].name);
    std::fprintf(f, ": %llu", static_cast<unsigned long long>(s.counters._buffer[i].value));
  }
  const auto& h = s.calib_health;
  std::fprintf(f,
               "}, \"calib_health\": {\"enabled\": %s, \"state\": ", h.enabled ? "true" : "false");
  put_json_string(f, h.state ? h.state : "");
  std::fputs(", \"reason\": ", f);
  put_json_string(f, h.reason ? h.reason : "");
  std::fprintf(f, ", \"drifting\": %s", h.drifting ? "true" : "false");
  put_number(f, "residual_mm", h.residual_mm, "%.4f");
  put_number(f, "baseline_mm", h.baseline_mm, "%.4f");
  put_number(f, "ratio", h.ratio, "%.4f");
  put_number(f, "peak_ratio", h.peak_ratio, "%.4f");
  std::fprintf(f, ", \"passes\": %llu, \"cells_compared\": %u}}\n",
               static_cast<unsigned long long>(h.passes), h.cells_compared);
  std::fflush(f);
}

}  // namespace echosight::headset
