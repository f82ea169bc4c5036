#pragma once
// Reads the points of the binary little-endian PLY files echosightd writes (docs/file-formats.md):
// cloud.ply (float x y z intensity, uint count) and truth_*.ply (float x y z, uchar label). Any
// vertex element with float or double x, y, z is read; `label` (any integer type) when present.
//
// Contract: throws std::runtime_error naming the path and what is wrong (not a PLY, not binary
// little endian, no x/y/z, truncated data, non-finite coordinates).
#include <string>
#include <vector>

#include "pipeline/sim/scene.h"

namespace echosight {

std::vector<TruthPoint> read_ply_points(const std::string& path);

}  // namespace echosight
