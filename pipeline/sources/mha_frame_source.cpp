#include "pipeline/sources/mha_frame_source.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>
#include <utility>

namespace echosight {

TimeNs mha_seconds_to_ns(double s) noexcept {
  // MhaSequence limits timestamps to |s| <= 1e9, well inside the int64 ns range.
  return static_cast<TimeNs>(std::llround(s * 1e9));
}

MhaFrameSource::MhaFrameSource(const std::string& path) : MhaFrameSource(MhaSequence(path)) {}

MhaFrameSource::MhaFrameSource(MhaSequence seq) : seq_(std::move(seq)) {
  if (!seq_.has_images())
    throw std::runtime_error(seq_.path() + ": no images (DimSize = 0 0 " +
                             std::to_string(seq_.frame_count()) +
                             "): a tracker buffer; frames.path must name the video buffer of "
                             "the pair (see docs/file-formats.md)");
  // "Earliest timestamp of the recording": the minimum, in case a file is not sorted.
  for (std::size_t i = 0; i < seq_.frame_count(); ++i) {
    const TimeNs t = mha_seconds_to_ns(seq_.timestamp(i));
    first_t_ = first_t_ ? std::min(*first_t_, t) : t;
  }
}

FrameSource::ReadResult MhaFrameSource::read(std::uint8_t* dst, FrameInfo* info) noexcept {
  if (ended_ || next_ >= seq_.frame_count()) return ReadResult::kEnd;
  const std::size_t i = next_++;
  info->source_index = i;
  info->t_capture_ns = mha_seconds_to_ns(seq_.timestamp(i)) + shift_ns_;
  info->reject = FrameReject::kNone;
  if (!seq_.read_next_frame(dst)) {
    // Truncated or corrupt data: nothing after this point can be trusted (the zlib stream
    // cannot resynchronise), so report this frame once and end.
    ended_ = true;
    info->reject = FrameReject::kCorrupt;
    return ReadResult::kRejected;
  }
  if (!seq_.image_ok(i)) {
    info->reject = FrameReject::kCorrupt;
    return ReadResult::kRejected;
  }
  return ReadResult::kFrame;
}

}  // namespace echosight
