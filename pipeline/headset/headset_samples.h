#pragma once
// What the headset makes of the DDS samples that are not point clouds (HeadsetScene takes
// those): a pose message as a transform, a status sample as one line of the status log.
// Everything in a sample is outside input (any participant on the domain may publish):
// non-finite numbers, names with quotes or control bytes are written so the line stays JSON.
#include <Eigen/Geometry>
#include <cstdio>

#include "echosight.h"
#include "ros2_types.h"

namespace echosight::headset {

// p's orientation normalised (a zero or non-finite quaternion gives the identity rotation).
Eigen::Isometry3d pose_from(const geometry_msgs_msg_dds__Pose_& p);

// One status sample as a JSON line (docs/dds.md, "Status log"), flushed.
void write_status_line(std::FILE* f, const echosight_msg_dds__PipelineStatus_& s);

}  // namespace echosight::headset
