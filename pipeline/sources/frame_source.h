#pragma once
// FrameSource: where grey frames come from (simulator, PLUS .mha, image folder, OpenCV capture).
//
// Contract
// - Constructed and opened on the main thread before the pipeline starts; may allocate and throw
//   (std::runtime_error naming the file and what is wrong) there.
// - read() is called only from the grabber thread. The simulator, .mha and live YUV4MPEG2
//   (Y4mPipeSource) sources do not allocate; OpenCV-backed sources (files, V4L2, a FIFO with
//   frames.stream_decoder = "ffmpeg", image folders) allocate inside OpenCV's decoders.
// - Timestamps are on the source's own timeline; the daemon calls set_time_shift() once before
//   start so that every source of a run lands on one CLOCK_MONOTONIC base (live sources ignore it).
#include <cstdint>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "pipeline/runtime/clock.h"

namespace echosight {

// Why a frame that a source produced was not usable. Counted by the grabber.
enum class FrameReject : std::uint8_t {
  kNone = 0,
  kBadSize,       // width/height differ from the configured fan geometry's image size
  kBadType,       // not 8-bit grey / BGR / BGRA
  kCorrupt,       // decoder or file error for this frame (truncated data, unreadable image)
  kBadTimestamp,  // missing, non-finite or going backwards
  kNoFrameSync,   // a live capture's frame with no frame-sync pulse of its own
  kStaleInPipe,   // a stream frame read from a backlog: when it arrived is unknown
  kCount
};
const char* frame_reject_name(FrameReject r);

struct FrameInfo {
  TimeNs t_capture_ns = 0;                  // shifted onto the run's time base
  std::uint64_t source_index = 0;           // the source's own frame number
  FrameReject reject = FrameReject::kNone;  // set with ReadResult::kRejected
};

class FrameSource {
 public:
  enum class ReadResult { kFrame, kRejected, kRetry, kEnd };
  virtual ~FrameSource() = default;

  virtual const char* name() const = 0;
  virtual int width() const = 0;  // size of every frame read() delivers
  virtual int height() const = 0;
  // Live sources (a capture device) cannot be paused: the grabber drops frames when the pool is
  // exhausted. Replays (files, simulator) wait for a free slot instead, so nothing is lost.
  virtual bool is_live() const { return false; }
  // Earliest timestamp of the recording (before shifting), if known at open.
  virtual std::optional<TimeNs> first_timestamp_ns() const { return std::nullopt; }
  virtual void set_time_shift(TimeNs shift_ns) { shift_ns_ = shift_ns; }
  // Number of frames if finite and known (for progress), else nullopt.
  virtual std::optional<std::uint64_t> frame_count() const { return std::nullopt; }
  // Source-specific counters (capture reopens, frames matched to frame-sync pulses, ...) for
  // summary.json frames.source_counters. Called from the main thread, may allocate.
  virtual std::vector<std::pair<std::string, std::uint64_t>> source_counters() const { return {}; }
  // Why the source ended before its data did (a damaged recording: where and why), "" when it
  // ended normally. Main thread, after the run.
  virtual std::string end_reason() const { return ""; }

  // Writes width()*height() grey bytes (row-major, no padding) to dst on kFrame.
  // kRejected: a frame was consumed but unusable (info->reject says why). kRetry: nothing yet
  // (live sources). kEnd: the source is exhausted.
  virtual ReadResult read(std::uint8_t* dst, FrameInfo* info) noexcept = 0;

 protected:
  TimeNs shift_ns_ = 0;
};

}  // namespace echosight
