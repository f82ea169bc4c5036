#pragma once
// SweepRecord: what the calibration keeps of a sweep: per frame its capture stamp and the
// image pixels of its echoes (the daemon's echo filter: the first strong echo on each beam,
// thinned to at most max_echoes_per_frame evenly over the beams), and every pose the pose
// source delivered. Frames are not kept, so a 60 s sweep is a few MB.
//
// record_sweep reads any FrameSource / PoseSource the daemon's source factory builds. Replays
// (simulator, files) are read one after the other, frames first, so the record is the same on
// every run; when either source is live (a capture device, RTDE, CAN) the poses are read on a
// second thread while the frames are read on the calling one, until the frame source ends,
// duration_s of frames have been read, or nothing arrived for live_wait_s; then poses until
// 0.2 s past the last frame (a live robot plays in real time what a replayed frame source
// may have rendered ahead of it).
//
// Contract: tool code (main thread; the pose thread lives only inside record_sweep);
// allocates; throws std::runtime_error naming the source when a frame does not match the fan.
#include <Eigen/Core>
#include <cstdint>
#include <functional>
#include <vector>

#include "pipeline/echo/echo_filter_params.h"
#include "pipeline/geometry/fan_geometry.h"
#include "pipeline/messages/pose_sample.h"
#include "pipeline/sources/frame_source.h"
#include "pipeline/sources/pose_source.h"

namespace echosight {

struct RecordedFrame {
  double t_s = 0;                     // capture stamp, seconds on the frame source's clock
  std::vector<Eigen::Vector2f> echo;  // echo positions, image pixels (x right, y down)
};

struct SweepRecord {
  std::vector<RecordedFrame> frames;  // every usable frame, echoes or not
  std::vector<PoseSample> poses;      // as delivered (t_sample_ns on the pose source's clock)
  std::uint64_t frames_rejected = 0, poses_rejected = 0;
  double frame_span_s() const {
    return frames.size() < 2 ? 0 : frames.back().t_s - frames.front().t_s;
  }
};

struct SweepRecordOptions {
  double duration_s = 0;          // stop after this much scan time (frame stamps); 0: the end
  int max_echoes_per_frame = 48;  // thinning, evenly over the beams
  double live_wait_s = 5.0;       // live sources: stop when nothing arrived for this long
  // Called about once a second while reading: frames so far and the scan time they span.
  std::function<void(std::size_t frames, double scan_s)> progress;
};

SweepRecord record_sweep(FrameSource& frames, PoseSource& poses, const FanGeometry& fan,
                         const EchoFilterParams& echo, const SweepRecordOptions& options = {});

}  // namespace echosight
