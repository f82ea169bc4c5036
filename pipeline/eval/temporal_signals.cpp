#include "pipeline/eval/temporal_signals.h"

#include <stdexcept>
#include <vector>

#include "pipeline/sim/sim_sources.h"
#include "pipeline/sources/mha_frame_source.h"
#include "pipeline/sources/mha_pair.h"
#include "pipeline/sources/mha_sequence.h"

namespace echosight {

TemporalSignals temporal_signals_from_sim(const std::shared_ptr<const Simulation>& sim,
                                          const LineDetectOptions& line) {
  TemporalSignals s;
  SimFrameSource frames(sim);
  std::vector<std::uint8_t> img(static_cast<std::size_t>(frames.width()) * frames.height());
  FrameInfo info;
  while (frames.read(img.data(), &info) == FrameSource::ReadResult::kFrame) {
    double d = 0;
    if (!detect_bottom_line(img.data(), frames.width(), frames.height(), sim->rig().fan, line, &d))
      continue;
    s.video_t_s.push_back(seconds_from_ns(info.t_capture_ns));
    s.video.push_back(d);
  }
  SimPoseSource poses(sim);
  PoseSample p;
  while (poses.read(&p, nullptr, nullptr) == PoseSource::ReadResult::kPose) {
    s.pose_t_s.push_back(seconds_from_ns(p.t_sample_ns));
    s.pose_position.emplace_back(p.position_m[0], p.position_m[1], p.position_m[2]);
  }
  return s;
}

FanGeometry linear_fan_for(int width, int height) {
  FanGeometry f;
  f.kind = FanGeometry::Kind::kLinear;
  f.image_width = width;
  f.image_height = height;
  f.origin_x_px = 0;
  f.origin_y_px = 0;
  f.radius_start_px = 0;
  f.radius_stop_px = height - 1;
  f.linear_x_start_px = 0;
  f.linear_x_stop_px = width - 1;
  return f;
}

TemporalSignals temporal_signals_from_mha(const std::string& path, const FanGeometry& fan,
                                          const MhaPoseOptions& pose_options,
                                          const LineDetectOptions& line) {
  return temporal_signals_from_mha_pair(path, path, fan, pose_options, line);
}

TemporalSignals temporal_signals_from_mha_pair(const std::string& path,
                                               const std::string& tracker_path,
                                               const FanGeometry& fan,
                                               const MhaPoseOptions& pose_options,
                                               const LineDetectOptions& line) {
  MhaSequence seq(path);
  if (tracker_path != path) check_mha_pair(seq, MhaSequence(tracker_path), pose_options);
  if (fan.image_width != seq.width() || fan.image_height != seq.height())
    throw std::runtime_error(path + ": frames are " + std::to_string(seq.width()) + "x" +
                             std::to_string(seq.height()) + ", the fan geometry expects " +
                             std::to_string(fan.image_width) + "x" +
                             std::to_string(fan.image_height));
  TemporalSignals s;
  std::vector<std::uint8_t> img(seq.frame_bytes());
  for (std::size_t i = 0; i < seq.frame_count(); ++i) {
    if (!seq.read_next_frame(img.data()))
      throw std::runtime_error(path + ": frame " + std::to_string(i) +
                               ": truncated or corrupt data");
    if (!seq.image_ok(i)) continue;
    double d = 0;
    if (!detect_bottom_line(img.data(), seq.width(), seq.height(), fan, line, &d)) continue;
    s.video_t_s.push_back(seq.timestamp(i));
    s.video.push_back(d);
  }
  MhaPoseSource poses(tracker_path, pose_options);
  PoseSample p;
  PoseReject why = PoseReject::kNone;
  for (;;) {
    const PoseSource::ReadResult r = poses.read(&p, &why, nullptr);
    if (r == PoseSource::ReadResult::kEnd) break;
    if (r != PoseSource::ReadResult::kPose) continue;
    const double t = seconds_from_ns(p.t_sample_ns);
    if (!s.pose_t_s.empty() && t <= s.pose_t_s.back()) continue;  // keep the stamps increasing
    s.pose_t_s.push_back(t);
    s.pose_position.emplace_back(p.position_m[0], p.position_m[1], p.position_m[2]);
  }
  return s;
}

}  // namespace echosight
