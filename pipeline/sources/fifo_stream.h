#pragma once
// What the two readers of a live video stream on a FIFO share (Y4mPipeSource, and
// VideoCaptureSource with frames.stream_decoder = "ffmpeg"): whether a writer holds the pipe,
// dropping the bytes a dead writer left, and the rule that refuses a frame whose bytes were
// already waiting for an unknown time. No allocation, no exceptions (the grabber's thread).
#include <cstddef>

#include "pipeline/runtime/clock.h"

namespace echosight {

enum class FifoWriter { kNone, kConnected, kGone };

// What the reader's own O_NONBLOCK read end sees: a FIFO read end reports POLLHUP once every
// writer has closed and until a new one opens; POLLIN alone means a writer is there with data.
FifoWriter fifo_writer(int read_fd) noexcept;

// With every writer gone, reads away what is left (the tail of a torn frame belongs to no
// stream); otherwise does nothing.
void drain_dead_writer(int read_fd) noexcept;

// Bytes found waiting more than this after the last frame had been read arrived at an unknown
// time (2 ms: half the frame-sync matcher's quarter-period tolerance at 60 frames/s).
constexpr TimeNs kStreamArrivalWindowNs = 2'000'000;

// True when a frame whose first bytes were already waiting (pending bytes at `asked_ns`) must
// be refused as stale_in_pipe: before any frame had been read, after a frame that ended with
// the next one's bytes already there, outside the arrival window, or with half a frame or more
// waiting.
inline bool frame_waited_in_pipe(TimeNs asked_ns, TimeNs last_read_ns, bool next_is_backlog,
                                 std::size_t pending, std::size_t frame_bytes) noexcept {
  return last_read_ns < 0 || next_is_backlog || asked_ns - last_read_ns > kStreamArrivalWindowNs ||
         2 * pending >= frame_bytes;
}

}  // namespace echosight
