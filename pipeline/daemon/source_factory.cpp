#include "daemon/source_factory.h"

#include <stdexcept>

#include "sim/sim_sources.h"
#include "sources/csv_pose_source.h"
#include "sources/image_folder_source.h"
#include "sources/mha_frame_source.h"
#include "sources/mha_pose_source.h"
#include "sources/video_capture_source.h"

namespace echosight {

SimConfig sim_config_for(const Config& config) {
  SimConfig s = config.sim;
  s.fan = config.fan;
  s.image_to_probe = config.image_to_probe;
  s.probe_to_flange = config.probe_to_flange;
  return s;
}

Sources make_sources(const Config& c) {
  Sources s;
  const int w = c.fan.image_width, h = c.fan.image_height;
  if (c.frames.source == "sim") {
    s.simulation = Simulation::create(sim_config_for(c));
    s.frames = std::make_unique<SimFrameSource>(s.simulation);
    s.poses = std::make_unique<SimPoseSource>(s.simulation);
    return s;
  }
  if (c.frames.source == "mha") s.frames = std::make_unique<MhaFrameSource>(c.frames.path);
  else if (c.frames.source == "folder") s.frames = std::make_unique<ImageFolderSource>(c.frames.path, w, h);
  else if (c.frames.source == "video") s.frames = std::make_unique<VideoCaptureSource>(c.frames.path, w, h);
  else throw std::runtime_error("frames.source: unknown source \"" + c.frames.source + "\"");

  if (c.poses.source == "csv") {
    s.poses = std::make_unique<CsvPoseSource>(c.poses.path);
  } else if (c.poses.source == "mha") {
    MhaPoseOptions o;
    o.tool = c.poses.mha_tool;
    o.reference = c.poses.mha_reference;
    s.poses = std::make_unique<MhaPoseSource>(c.poses.path, o);
  } else {
    throw std::runtime_error("poses.source: unknown source \"" + c.poses.source + "\"");
  }
  return s;
}

}  // namespace echosight
