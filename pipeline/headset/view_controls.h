#pragma once
// ViewControls: the interactive window's mouse and keys, as events in, view state out: the
// orbit camera (orbit_camera.h), the layers drawn (view_layers.h) and whether to quit. Free of
// any GUI toolkit, so it is tested without a display; headset_main.cpp translates OpenCV
// highgui's mouse callback and waitKey codes into these calls.
//   left drag: orbit;  shift + left drag or middle drag: pan;  right drag: zoom (down: nearer);
//   wheel: zoom;  + / -: zoom;  s f g o c l p (or 1..7): toggle scene, frames, segmentation,
//   object, completion, legend, probe;  r: reset the view;  q or Esc: quit.
#include <string>

#include "pipeline/headset/orbit_camera.h"
#include "pipeline/headset/view_layers.h"

namespace echosight::headset {

enum class MouseButton { kLeft, kMiddle, kRight };

class ViewControls {
 public:
  static constexpr double kZoomPerPixel = 0.01;  // right drag: distance x exp(dy * this)
  static constexpr double kZoomPerNotch = 0.9;   // wheel / key: distance x this per step in

  ViewControls(const Layers& layers, double focal_px) : layers_(layers), focal_px_(focal_px) {}

  void press(MouseButton b, int x, int y, bool shift);
  void move(int x, int y);  // pointer moved (acts only while a button is held)
  void release();
  // Wheel notches (OpenCV: +-120 per notch; > 0 away from the user: nearer).
  void wheel(int delta);
  // A key (waitKey code, low 8 bits); returns false when it asks to quit.
  bool key(int code);

  OrbitCamera& camera() { return camera_; }
  const OrbitCamera& camera() const { return camera_; }
  const Layers& layers() const { return layers_; }
  bool quit() const { return quit_; }
  // The user moved the view (since construction or the last reset): the window keeps it
  // instead of following the default view.
  bool touched() const { return touched_; }
  // Something changed since the last call (the window redraws).
  bool take_changed();

  // The key help line drawn at the bottom of the window.
  static std::string help();

 private:
  enum class Drag { kNone, kOrbit, kPan, kZoom };
  Layers layers_;
  double focal_px_;
  OrbitCamera camera_;
  Drag drag_ = Drag::kNone;
  int last_x_ = 0, last_y_ = 0;
  bool quit_ = false, touched_ = false, changed_ = true;
};

}  // namespace echosight::headset
