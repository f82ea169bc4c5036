#pragma once
// PLUS's two-file form: a video buffer and a tracker buffer, two sequence metafiles recorded
// by one PLUS process, as its TemporalCalibration tool reads them (--video-seq-file /
// --tracker-seq-file). Both are stamped on PLUS's one system clock, so a pair replays like a
// one-file recording: the frames from the video buffer, the poses from the tracker buffer,
// interpolated to the frame times as for any pose source. See docs/file-formats.md.
//
// check_mha_pair is the check a pair gets before either source is built, so that a swapped or
// mismatched pair fails with one message naming the file, instead of as an empty cloud:
//  - the video buffer has images (DimSize W H N, W and H > 0);
//  - the tracker buffer has the tool (and reference) transform in some frame, and at least one
//    frame where they are usable (status OK, 16 finite numbers);
//  - the usable time ranges overlap.
// Contract: main thread, at start-up; allocates; throws std::runtime_error.
#include <cstddef>
#include <string>

#include "pipeline/sources/mha_pose_source.h"
#include "pipeline/sources/mha_sequence.h"

namespace echosight {

struct MhaPairSummary {
  std::size_t video_frames = 0;                    // frames with ImageStatus OK (or no status)
  std::size_t tracker_frames = 0;                  // frames of the tracker buffer
  std::size_t tracker_usable = 0;                  // of those, with the transforms usable
  double video_first_s = 0, video_last_s = 0;      // Seq_FrameNNNN_Timestamp, seconds
  double tracker_first_s = 0, tracker_last_s = 0;  // over the usable tracker frames
  double overlap_s = 0;                            // length of the common time range
};

MhaPairSummary check_mha_pair(const MhaSequence& video, const MhaSequence& tracker,
                              const MhaPoseOptions& poses);

// One line: "video 97 frames 345.628..353.186 s, tracker 194 samples (190 usable) ...".
std::string describe_mha_pair(const MhaPairSummary& s);

}  // namespace echosight
