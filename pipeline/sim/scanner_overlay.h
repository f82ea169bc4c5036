#pragma once
// The static screen furniture a scanner draws around its image (grabbed from the VGA output
// along with it): lines of text, a depth scale with centimetre ticks, a focus marker and a logo.
// Everything is drawn outside the fan, at least 3 px clear of it, so an echo filter that
// samples only inside the fan never sees it.
//
// Contract: a plain function, called once by FanRenderer's constructor (allocates nothing
// itself; writes the caller's buffer).
#include <cstdint>

#include "pipeline/geometry/fan_geometry.h"

namespace echosight {

// Writes the overlay into img (fan.image_width * fan.image_height bytes, row-major): 0 inside
// the fan and where nothing is drawn. mm_per_px: depth-scale spacing along the central beam.
void draw_scanner_overlay(const FanGeometry& fan, double mm_per_px, std::uint8_t* img);

// True where (x, y) is within margin_px of the fan sector (so nothing may be drawn there).
bool near_fan(const FanGeometry& fan, double x, double y, double margin_px);

}  // namespace echosight
