#pragma once
// fan-detect: estimates where the scanner draws its image (FanGeometry) from grabbed frames.
//
// Method (docs/fan-geometry.md): per-pixel maximum over the frames; content = pixels brighter
// than the black surround (threshold from the background's histogram peak), largest connected
// part, holes filled; edge points = sub-pixel midpoints between content and background pixels
// (the image border is not an edge); straight edges found by sequential RANSAC and refined by
// total least squares; every plausible pair of sides is completed into a fan (convex: apex =
// intersection, angles from the side directions, radii from the arcs' edge points; linear:
// two parallel vertical sides, top and bottom from the content) and the candidate whose mask
// best matches the content (IoU) wins.
//
// Pixel coordinates: pixel (x, y) has its centre at (x, y), as FanGeometry::contains() uses.
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "pipeline/geometry/fan_geometry.h"

namespace echosight {

struct FanEdgeFit {
  double normal_x = 0, normal_y = 0, offset = 0;  // the line normal . p = offset (unit normal)
  int points = 0;                                 // edge points on it
  double length_px = 0;                           // extent of those points along the line
  double rms_px = 0;                              // their distance to the line
};

struct FanDetection {
  FanGeometry fan;
  int frames = 0;
  int background_level = 0;  // grey level of the surround
  int threshold = 0;         // content = max image >= threshold
  std::size_t content_px = 0;
  double coverage = 0;   // share of content pixels inside the fan
  double precision = 0;  // share of fan pixels that are content
  double iou = 0;
  FanEdgeFit left, right;                          // the two sides (left = smaller x)
  int inner_arc_points = 0, outer_arc_points = 0;  // convex: edge points on the arcs
  double inner_arc_rms_px = 0, outer_arc_rms_px = 0;
};

// Per-pixel maximum of 8-bit frames (grey, BGR or BGRA, all the same size). Throws
// std::runtime_error for no frames, mixed sizes or another pixel type.
cv::Mat fan_max_image(const std::vector<cv::Mat>& frames);
// 255 where the scanner drew content: max_image >= threshold, the largest connected part,
// holes filled. *background and *threshold (optional) receive the levels used; threshold 0 =
// choose automatically.
cv::Mat fan_content_mask(const cv::Mat& max_image, int threshold = 0, int* background = nullptr,
                         int* threshold_used = nullptr);
// Throws std::runtime_error when no fan can be found (no black surround, no side edges).
FanDetection detect_fan_detailed(const cv::Mat& max_image, int threshold = 0);
// The entry point of the brief: geometry from frames, a human-readable fit summary in *report.
FanGeometry detect_fan(const std::vector<cv::Mat>& frames, std::string* report);

std::string fan_report(const FanDetection& d);  // multi-line summary (no trailing newline)
std::string fan_toml(const FanGeometry& fan);   // the [fan] section, config keys
std::string fan_json(const FanDetection& d, const std::string& source);

// `echosightd fan-detect FILE... [--json] [--threshold N] [--overlay PNG]`. argv[0] is the
// subcommand's name. Returns the process exit status (0 ok, 1 failure, 2 usage).
int fan_detect_command(int argc, char** argv);

}  // namespace echosight
