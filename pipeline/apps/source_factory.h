#pragma once
// Builds the frame and pose sources a Config names (main thread, before the pipeline starts).
// Throws std::runtime_error naming the source and file when one cannot be opened.
#include <memory>

#include "pipeline/config/config.h"
#include "pipeline/sources/frame_source.h"
#include "pipeline/sources/pose_source.h"

namespace echosight {

class Simulation;

struct Sources {
  std::unique_ptr<FrameSource> frames;
  std::unique_ptr<PoseSource> poses;
  std::shared_ptr<const Simulation> simulation;  // set when the simulator is the source
};

Sources make_sources(const Config& config);

}  // namespace echosight
