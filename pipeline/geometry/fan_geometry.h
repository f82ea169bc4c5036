#pragma once
// Where the scanner draws its image inside a grabbed video frame, in pixels.
//
// Convex (curvilinear) probes: beams fan out from an apex `origin_px` (which may lie above the
// visible image); a beam at angle a (radians, from the image +y axis towards +x) covers the
// pixels origin + r * (sin a, cos a) for r in [radius_start_px, radius_stop_px].
// Linear probes: beams are parallel image columns from linear_x_start_px to linear_x_stop_px,
// starting at row origin_y_px + radius_start_px and ending at origin_y_px + radius_stop_px.
// Pixels outside the clip rectangle are never sampled (the scanner's overlays live there).
// The names follow PLUS (FanOriginPixel, FanRadiusStartPixel, FanRadiusStopPixel, FanAnglesDeg,
// ClipRectangleOrigin / ClipRectangleSize) so a PLUS configuration translates key by key.
#include <string>

namespace echosight {

struct FanGeometry {
  enum class Kind { kConvex, kLinear };
  Kind kind = Kind::kConvex;
  int image_width = 820;  // pixels of the frame the grabber delivers
  int image_height = 616;
  double origin_x_px = 410.0;  // convex: apex; linear: only origin_y_px is used (transducer row)
  double origin_y_px = 0.0;
  double radius_start_px = 0.0;
  double radius_stop_px = 600.0;
  double angle_min_rad = -0.8377580409572781;  // -48 degrees
  double angle_max_rad = 0.8377580409572781;   // +48 degrees
  double linear_x_start_px = 0.0;
  double linear_x_stop_px = 0.0;
  int clip_x = 0;  // clip rectangle, pixels; clip_w/h == 0 means the whole frame
  int clip_y = 0;
  int clip_w = 0;
  int clip_h = 0;

  // Beam b of n (0 <= b < n): the pixel where the beam's range 0 lies and its unit direction.
  // Convex: the apex and (sin a, cos a); linear: (x_b, origin_y) and (0, 1).
  void beam(int b, int n, double* start_x, double* start_y, double* dir_x, double* dir_y) const;
  double beam_angle_rad(int b, int n) const;
  // True where (x, y) is inside both the fan sector and the clip rectangle.
  bool contains(double x, double y) const;
  // Empty string when usable, else what is wrong (names the field).
  std::string validate() const;
};

}  // namespace echosight
