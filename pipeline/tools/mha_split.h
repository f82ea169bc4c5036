#pragma once
// Splits a one-file PLUS recording (images and transforms in one .mha) into PLUS's two-file
// form: a video buffer and a tracker buffer, as PLUS's TemporalCalibration tool reads them
// (--video-seq-file / --tracker-seq-file) and as EditSequenceFile-style editing produces them.
// `../shared/data/plus/` holds no pair recorded by PLUS, so the two-file path is checked on the
// real one-file recording written out this way (docs/file-formats.md).
//  - video buffer: the input's header with every per-frame <Name>Transform and
//    <Name>TransformStatus field removed (Timestamp, ImageStatus and the global keys kept, byte
//    for byte), then the input's pixel data copied unchanged (compressed stays compressed).
//  - tracker buffer: `DimSize = 0 0 M`, no pixel data, per sample every transform with its
//    status and the Timestamp, as PLUS writes a tracker-only buffer. With upsample 1 and
//    stride 1 the values are the input's strings, unchanged; upsample U inserts U - 1 samples
//    between consecutive frames (times and translations linear, rotations slerped; INVALID
//    where either neighbour is not OK), then stride K keeps every K-th sample; `invalid` marks
//    output samples' `invalid_transform` status INVALID (a tracker that lost the tool).
// Contract: tool code; allocates; throws std::runtime_error naming the file.
#include <cstddef>
#include <string>
#include <vector>

namespace echosight {

struct MhaSplitOptions {
  int tracker_upsample = 1;          // tracker samples per frame interval (1: one per frame)
  int tracker_stride = 1;            // keep every K-th tracker sample
  std::vector<std::size_t> invalid;  // output tracker samples to mark INVALID
  std::string invalid_transform = "ProbeToTracker";
};

struct MhaSplitResult {
  std::size_t video_frames = 0;
  std::size_t tracker_samples = 0;
  std::size_t marked_invalid = 0;
};

MhaSplitResult split_mha_recording(const std::string& input, const std::string& video_out,
                                   const std::string& tracker_out,
                                   const MhaSplitOptions& options = {});

}  // namespace echosight
