#pragma once
// SyncedFrameMsg: a frame with the pose at its (offset-corrected) capture time, or a drop reason.
// Producer: synchronizer. Consumer: echo filter. Dropped frames still travel so the echo filter,
// the pool slot's last user, can hand the slot back; they carry no pose.
#include <cstdint>

#include "pipeline/messages/frame_header.h"
#include "pipeline/messages/frame_msg.h"

namespace echosight {

enum class SyncDrop : std::uint8_t {
  kNone = 0,
  kNoPoseInTime,     // no bracketing poses arrived within sync.max_wait_s
  kPoseGap,          // the bracketing poses are further apart than sync.max_gap_s
  kBeforeFirstPose,  // frame is older than every pose we hold
  kPosesEnded,       // the pose source ended before covering the frame
  kOverload,         // dropped oldest-first because the backlog exceeded sync.overload_backlog
};
const char* sync_drop_name(SyncDrop d);

struct SyncedFrameMsg {
  FrameMsg frame;
  TimeNs t_pose_ns = 0;    // frame time on the pose clock (t_capture + sync.time_offset_s)
  TimeNs t_ready_ns = 0;   // when the frame and both bracketing poses were available
  TimeNs t_synced_ns = 0;  // when the synchronizer pushed this message (FrameTrace::synced_ns)
  SyncDrop drop = SyncDrop::kNone;
  double tracked_to_base_position_m[3] = {0, 0, 0};
  double tracked_to_base_xyzw[4] = {0, 0, 0, 1};
};

// The header the echo filter's batch starts from: the frame, its times, the stamps of the
// grabber and the synchronizer, its pose; count 0.
inline FrameHeader frame_header_of(const SyncedFrameMsg& s) noexcept {
  FrameHeader h;
  h.frame_seq = s.frame.seq;
  h.t_capture_ns = s.frame.t_capture_ns;
  h.t_ready_ns = s.t_ready_ns;
  h.trace.grabbed_ns = s.frame.t_grabbed_ns;
  h.trace.synced_ns = s.t_synced_ns;
  for (int i = 0; i < 3; ++i) h.tracked_to_base_position_m[i] = s.tracked_to_base_position_m[i];
  for (int i = 0; i < 4; ++i) h.tracked_to_base_xyzw[i] = s.tracked_to_base_xyzw[i];
  return h;
}

}  // namespace echosight
