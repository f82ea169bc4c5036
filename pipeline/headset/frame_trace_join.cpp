#include "pipeline/headset/frame_trace_join.h"

#include <utility>

namespace echosight::headset {

void leg_durations(const JoinedFrame& f, TimeNs out[kLegCount]) {
  const TraceStamps& t = f.trace;
  const TimeNs at[kLegCount + 1] = {t.capture_ns,   t.grabbed_ns, t.synced_ns, t.echoed_ns,
                                    t.projected_ns, t.hashed_ns,  t.write_ns,  f.received_ns};
  for (int i = 0; i < kLegCount; ++i) out[i] = at[i + 1] - at[i];
}

void FrameTraceJoin::add_batch(TimeNs capture_ns, TimeNs received_ns) {
  batches_.push_back({capture_ns, received_ns});
  merge();
  if (batches_.size() > kMaxWaiting) batches_.pop_front(), ++lone_batches_;
}

void FrameTraceJoin::add_trace(const TraceStamps& t) {
  traces_.push_back(t);
  merge();
  if (traces_.size() > kMaxWaiting) traces_.pop_front(), ++lone_traces_;
}

void FrameTraceJoin::merge() {
  while (!batches_.empty() && !traces_.empty()) {
    const Batch& b = batches_.front();
    const TraceStamps& t = traces_.front();
    const TimeNs d = b.capture_ns - t.capture_ns;
    if (d <= tolerance_ns_ && d >= -tolerance_ns_) {
      out_.push_back({t, b.received_ns});
      ++joined_;
      batches_.pop_front();
      traces_.pop_front();
    } else if (d < 0) {
      ++lone_batches_;
      batches_.pop_front();
    } else {
      ++lone_traces_;
      traces_.pop_front();
    }
  }
}

std::vector<JoinedFrame> FrameTraceJoin::take_joined() { return std::exchange(out_, {}); }

}  // namespace echosight::headset
