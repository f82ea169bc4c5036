#pragma once
// Inputs of the temporal calibration (temporal_calibration.h), from the simulator or from a PLUS
// sequence metafile. Frames are read once, in order; only the line distance per frame is kept.
//  - sim: SimFrameSource / SimPoseSource of one Simulation (the stamps the daemon would see,
//    video_delay_s, pose jitter and frame drops included; the daemon's time shift left out);
//    positions are FlangeToBase translations (metres).
//  - mha: every frame with ImageStatus OK, its Seq_FrameNNNN_Timestamp; the per-frame pose
//    (MhaPoseSource: inverse(reference) * tool, metres), rejected poses left out. A PLUS file has
//    one pose per frame, both already on one clock, so the offset it gives is what remains after
//    PLUS's own synchronisation.
//
// Contract: tool code; allocates; throws std::runtime_error naming the file / what is missing.
#include <string>

#include "pipeline/eval/temporal_calibration.h"
#include "pipeline/sim/simulation.h"
#include "pipeline/sources/mha_pose_source.h"

namespace echosight {

TemporalSignals temporal_signals_from_sim(const std::shared_ptr<const Simulation>& sim,
                                          const LineDetectOptions& line = {});

// fan: where the beams are in the file's images (for a file without a config: a linear fan over
// every column, see linear_fan_for).
TemporalSignals temporal_signals_from_mha(const std::string& path, const FanGeometry& fan,
                                          const MhaPoseOptions& poses,
                                          const LineDetectOptions& line = {});
// PLUS's two-file form (pipeline/sources/mha_pair.h): the line from the video buffer's frames,
// the positions from the tracker buffer's poses, each at its own rate and count (the estimator
// resamples the pose signal to the frame times). The pair is checked first (check_mha_pair);
// INVALID tracker frames are left out. With video == tracker it is the one-file form above.
TemporalSignals temporal_signals_from_mha_pair(const std::string& video, const std::string& tracker,
                                               const FanGeometry& fan, const MhaPoseOptions& poses,
                                               const LineDetectOptions& line = {});

// A linear "fan" over the whole image: every column a beam, from row 0 to the last row.
FanGeometry linear_fan_for(int width, int height);

}  // namespace echosight
