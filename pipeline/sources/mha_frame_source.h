#pragma once
// MhaFrameSource: replays the frames of a PLUS sequence metafile (.mha / .igs.mha) in file order.
// t_capture_ns = Seq_FrameNNNN_Timestamp (seconds) in ns + the run's time shift. A frame whose
// ImageStatus is not OK is consumed and rejected (kCorrupt); a data block that turns out to be
// truncated or corrupt while streaming gives one kRejected(kCorrupt), then kEnd.
// A file without images (a tracker buffer, DimSize 0 0 N) is refused at construction.
// read() streams from the file into the caller's buffer and allocates nothing after frame 0.
#include <string>

#include "pipeline/sources/frame_source.h"
#include "pipeline/sources/mha_sequence.h"

namespace echosight {

class MhaFrameSource final : public FrameSource {
 public:
  explicit MhaFrameSource(const std::string& path);  // throws std::runtime_error (see MhaSequence)
  explicit MhaFrameSource(MhaSequence seq);          // takes an opened sequence

  const char* name() const override { return "mha"; }
  int width() const override { return seq_.width(); }
  int height() const override { return seq_.height(); }
  std::optional<TimeNs> first_timestamp_ns() const override { return first_t_; }
  std::optional<std::uint64_t> frame_count() const override { return seq_.frame_count(); }
  ReadResult read(std::uint8_t* dst, FrameInfo* info) noexcept override;

  const MhaSequence& sequence() const { return seq_; }
  // Why the data ended early ("" when it did not).
  const char* data_error() const { return seq_.error(); }

 private:
  MhaSequence seq_;
  std::optional<TimeNs> first_t_;
  std::size_t next_ = 0;
  bool ended_ = false;
};

// Seconds (as PLUS writes them) to integer nanoseconds, rounded rather than truncated so that
// 345.627957 s becomes ...957000000 ns and not ...956999999.
TimeNs mha_seconds_to_ns(double s) noexcept;

}  // namespace echosight
