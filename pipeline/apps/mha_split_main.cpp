// echosight-mha-split: writes a one-file PLUS recording (images and transforms in one .mha) as
// PLUS's two-file form, a video buffer and a tracker buffer (pipeline/tools/mha_split.h,
// docs/file-formats.md), optionally with the tracker at another rate or with INVALID samples:
//   echosight-mha-split IN.mha --video VIDEO.mha --tracker TRACKER.mha
//                       [--tracker-upsample N] [--tracker-stride K] [--invalid 3,40,41]
#include <cstdio>
#include <string>

#include "pipeline/cli/cli_app.h"
#include "pipeline/tools/mha_split.h"

using namespace echosight;

int main(int argc, char** argv) {
  cli::App app{
      "echosight-mha-split: write a one-file PLUS sequence metafile as PLUS's two-file form "
      "(a video buffer without transforms, a tracker buffer with DimSize 0 0 N and no images), "
      "as PLUS's TemporalCalibration reads them (--video-seq-file / --tracker-seq-file)"};
  std::string input, video, tracker;
  MhaSplitOptions o;
  app.add_option("input", input, "one-file recording (.mha / .igs.mha)")->required();
  app.add_option("--video", video, "video buffer to write (.mha)")->required();
  app.add_option("--tracker", tracker, "tracker buffer to write (.mha)")->required();
  app.add_option("--tracker-upsample", o.tracker_upsample,
                 "tracker samples per frame interval: N - 1 interpolated samples between "
                 "consecutive frames (default 1)")
      ->check(cli::Range(1, 100));
  app.add_option("--tracker-stride", o.tracker_stride,
                 "keep every K-th tracker sample (after upsampling; default 1)")
      ->check(cli::Range(1, 1000));
  app.add_option("--invalid", o.invalid,
                 "tracker samples (output indices) whose --invalid-transform status becomes "
                 "INVALID")
      ->delimiter(',');
  app.add_option("--invalid-transform", o.invalid_transform,
                 "transform marked by --invalid (default ProbeToTracker)");
  ECHOSIGHT_CLI_PARSE(app, argc, argv);
  try {
    const MhaSplitResult r = split_mha_recording(input, video, tracker, o);
    std::printf("%s: %zu frames; %s: %zu samples (%zu marked INVALID)\n", video.c_str(),
                r.video_frames, tracker.c_str(), r.tracker_samples, r.marked_invalid);
    return 0;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "echosight-mha-split: %s\n", e.what());
    return 1;
  }
}
