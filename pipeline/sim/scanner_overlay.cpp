#include "pipeline/sim/scanner_overlay.h"

#include <algorithm>
#include <cmath>
#include <cstring>

#include "pipeline/sim/sim_random.h"

namespace echosight {

bool near_fan(const FanGeometry& fan, double x, double y, double m) {
  const double dx = x - fan.origin_x_px, dy = y - fan.origin_y_px;
  const double r = std::hypot(dx, dy);
  if (r < fan.radius_start_px - m || r > fan.radius_stop_px + m) return false;
  const double a = std::atan2(dx, dy);
  const double slack = r > 1 ? m / r : 3.2;
  return a >= fan.angle_min_rad - slack && a <= fan.angle_max_rad + slack;
}

namespace {

struct Canvas {
  std::uint8_t* img;
  int w, h;
  void rect(int x, int y, int rw, int rh, std::uint8_t v) const {
    for (int yy = std::max(0, y); yy < std::min(h, y + rh); ++yy)
      for (int xx = std::max(0, x); xx < std::min(w, x + rw); ++xx) img[yy * w + xx] = v;
  }
  // A line of pseudo text: 5x7 glyphs from a hash (no font needed, looks like text at a glance).
  void text(int x, int y, int chars, std::uint64_t key, std::uint8_t v) const {
    for (int c = 0; c < chars; ++c) {
      const std::uint64_t g = sim_random::hash(key, static_cast<std::uint64_t>(c));
      if ((g & 7) == 0) continue;  // a space now and then
      for (int row = 0; row < 7; ++row)
        for (int col = 0; col < 5; ++col)
          if ((g >> (8 + row * 5 + col)) & 1) rect(x + c * 6 + col, y + row, 1, 1, v);
    }
  }
  void ring(double cx, double cy, double r0, double r1, std::uint8_t v) const {
    for (int yy = static_cast<int>(cy - r1) - 1; yy <= static_cast<int>(cy + r1) + 1; ++yy)
      for (int xx = static_cast<int>(cx - r1) - 1; xx <= static_cast<int>(cx + r1) + 1; ++xx) {
        const double r = std::hypot(xx - cx, yy - cy);
        if (r >= r0 && r <= r1 && xx >= 0 && yy >= 0 && xx < w && yy < h) img[yy * w + xx] = v;
      }
  }
};

}  // namespace

void draw_scanner_overlay(const FanGeometry& fan, double mm_per_px, std::uint8_t* img) {
  const int w = fan.image_width, h = fan.image_height;
  std::memset(img, 0, static_cast<std::size_t>(w) * h);
  const Canvas c{img, w, h};
  // Top left: patient / preset / probe lines; bottom left: gain, depth, frame rate.
  for (int line = 0; line < 4; ++line)
    c.text(8, 8 + line * 11, 22 - 3 * line, 0x7465787400 + line, 210);
  for (int line = 0; line < 3; ++line) c.text(8, h - 40 + line * 11, 14, 0x6761696e00 + line, 190);
  // Top right: a logo (ring around a disc) and a short label under it.
  c.ring(w - 34.0, 26.0, 11.0, 15.0, 230);
  c.ring(w - 34.0, 26.0, 0.0, 6.0, 230);
  c.text(w - 70, 48, 9, 0x6c6f676f, 200);
  // Right edge: depth scale, a tick per centimetre along the central beam (long every 5 cm),
  // and the focus marker (a small triangle) at 6 cm.
  const double px_per_cm = 10.0 / mm_per_px;
  for (int k = 0;; ++k) {
    const double y = fan.origin_y_px + fan.radius_start_px + k * px_per_cm;
    if (y >= h) break;
    const int len = k % 5 == 0 ? 9 : 5;
    c.rect(w - 2 - len, static_cast<int>(std::lround(y)), len, 2, 180);
  }
  const int fy =
      static_cast<int>(std::lround(fan.origin_y_px + fan.radius_start_px + 6 * px_per_cm));
  for (int i = 0; i < 5; ++i) c.rect(w - 20 + i, fy - (4 - i), 1, 2 * (4 - i) + 1, 220);
  // Nothing may touch the fan: clear a 3 px margin around it (the scale's ticks pass close to
  // the fan's far corner).
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x)
      if (img[y * w + x] && near_fan(fan, x, y, 3.0)) img[y * w + x] = 0;
}

}  // namespace echosight
