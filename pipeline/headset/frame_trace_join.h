#pragma once
// FrameTraceJoin: pairs each frame batch the headset received (rt/echosight/frame_points) with
// its stage stamps (rt/echosight/frame_trace), so capture-to-glasses latency splits by stage.
// The two topics share no key: a batch carries its capture stamp as wall time, its trace as
// CLOCK_MONOTONIC. On one computer both processes see the same realtime-monotonic offset, so
// the batch's capture stamp minus this process's offset is the trace's capture_ns to within the
// clocks' slew since the daemon started (microseconds); pairs within `tolerance` are matched.
// Both streams arrive in capture order (one writer each, reliable, in order), so the join is a
// merge of two sorted queues: an entry older than the other queue's head has no partner (its
// sample was overwritten in a history, or the trace topic is off) and is counted.
// Not real-time code: the headset tool may allocate.
#include <cstdint>
#include <deque>
#include <vector>

#include "pipeline/runtime/clock.h"

namespace echosight::headset {

// Monotonic stamps of one frame, as the daemon's FrameTrace_ carries them.
struct TraceStamps {
  std::uint64_t frame_seq = 0;
  TimeNs capture_ns = 0, grabbed_ns = 0, synced_ns = 0, echoed_ns = 0, projected_ns = 0,
         hashed_ns = 0, write_ns = 0;
  std::uint32_t points = 0;
};

struct JoinedFrame {
  TraceStamps trace;
  TimeNs received_ns = 0;  // the batch's receipt here, CLOCK_MONOTONIC
};

// The legs of capture -> glasses, in order (names as in docs/hil-soak.md).
inline constexpr int kLegCount = 7;
inline constexpr const char* kLegNames[kLegCount] = {
    "grab", "pose_wait", "echo_filter", "back_projection", "hash", "publish", "transport"};
// Leg durations of a joined frame, ns.
void leg_durations(const JoinedFrame& f, TimeNs out[kLegCount]);

class FrameTraceJoin {
 public:
  // Entries kept waiting for a partner at most (the trace topic may be off): older ones count
  // as unmatched.
  static constexpr std::size_t kMaxWaiting = 4096;

  explicit FrameTraceJoin(TimeNs tolerance_ns = 2'000'000) : tolerance_ns_(tolerance_ns) {}
  // capture_ns: the batch's capture stamp converted to CLOCK_MONOTONIC.
  void add_batch(TimeNs capture_ns, TimeNs received_ns);
  void add_trace(const TraceStamps& t);
  // Pairs found since the last call (moved out).
  std::vector<JoinedFrame> take_joined();

  std::uint64_t joined() const { return joined_; }
  std::uint64_t batches_without_trace() const { return lone_batches_; }
  std::uint64_t traces_without_batch() const { return lone_traces_; }
  // Entries still waiting for a partner (at the end: unmatched).
  std::size_t pending() const { return batches_.size() + traces_.size(); }

 private:
  struct Batch {
    TimeNs capture_ns, received_ns;
  };
  void merge();

  TimeNs tolerance_ns_;
  std::deque<Batch> batches_;
  std::deque<TraceStamps> traces_;
  std::vector<JoinedFrame> out_;
  std::uint64_t joined_ = 0, lone_batches_ = 0, lone_traces_ = 0;
};

}  // namespace echosight::headset
