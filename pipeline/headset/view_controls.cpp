#include "pipeline/headset/view_controls.h"

#include <cmath>
#include <utility>

namespace echosight::headset {

void ViewControls::press(MouseButton b, int x, int y, bool shift) {
  drag_ = b == MouseButton::kRight             ? Drag::kZoom
          : b == MouseButton::kMiddle || shift ? Drag::kPan
                                               : Drag::kOrbit;
  last_x_ = x;
  last_y_ = y;
}

void ViewControls::move(int x, int y) {
  if (drag_ == Drag::kNone) return;
  const int dx = x - last_x_, dy = y - last_y_;
  last_x_ = x;
  last_y_ = y;
  if (dx == 0 && dy == 0) return;
  switch (drag_) {
    case Drag::kOrbit:
      camera_.orbit(dx, dy);
      break;
    case Drag::kPan:
      camera_.pan(dx, dy, focal_px_);
      break;
    case Drag::kZoom:
      camera_.zoom(std::exp(-dy * kZoomPerPixel));
      break;
    case Drag::kNone:
      break;
  }
  touched_ = changed_ = true;
}

void ViewControls::release() { drag_ = Drag::kNone; }

void ViewControls::wheel(int delta) {
  if (delta == 0) return;
  camera_.zoom(std::pow(kZoomPerNotch, delta / 120.0));
  touched_ = changed_ = true;
}

bool ViewControls::key(int code) {
  if (code < 0) return true;
  code &= 0xff;
  if (code == 'q' || code == 'Q' || code == 27) {
    quit_ = changed_ = true;
    return false;
  }
  if (code == 'r' || code == 'R') {
    camera_.reset();
    touched_ = false;
    changed_ = true;
    return true;
  }
  if (code == '+' || code == '=' || code == '-' || code == '_') {
    const bool in = code == '+' || code == '=';
    camera_.zoom(in ? kZoomPerNotch : 1.0 / kZoomPerNotch);
    touched_ = changed_ = true;
    return true;
  }
  for (int i = 0; i < kLayerCount; ++i)
    if (code == kLayerInfo[i].key || code == kLayerInfo[i].key - 'a' + 'A' || code == '1' + i) {
      layers_.toggle(static_cast<Layer>(i));
      changed_ = true;
    }
  return true;
}

bool ViewControls::take_changed() { return std::exchange(changed_, false); }

std::string ViewControls::help() {
  return "drag: orbit  shift/mid: pan  right/wheel/+-: zoom  sfgoclp: layers  r: reset  q: "
         "quit";
}

}  // namespace echosight::headset
