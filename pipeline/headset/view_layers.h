#pragma once
// The layers of the headset's view, each drawn or not (--layers, the window's keys). One table
// of names and keys so the command line, the window and the docs agree.
#include <array>
#include <string>
#include <string_view>

namespace echosight::headset {

enum class Layer {
  kScene,         // the scene snapshot's voxels
  kFrames,        // frame points newer than the snapshot
  kSegmentation,  // the labelled region of interest
  kObject,        // the object of interest: its box outlined, the rest of the scene dimmed
  kCompletion,    // the completed object: measured points solid, inferred ones hatched
  kLegend,        // class name + swatch of every label drawn
  kProbe,         // the probe's origin and axes
};
inline constexpr int kLayerCount = 7;

struct LayerInfo {
  const char* name;
  char key;  // the window's toggle key (digits 1..7 toggle them in this order too)
};
inline constexpr LayerInfo kLayerInfo[kLayerCount] = {
    {"scene", 's'},      {"frames", 'f'}, {"segmentation", 'g'}, {"object", 'o'},
    {"completion", 'c'}, {"legend", 'l'}, {"probe", 'p'}};

class Layers {
 public:
  Layers() { on_.fill(true); }
  bool operator[](Layer l) const { return on_[static_cast<std::size_t>(l)]; }
  void set(Layer l, bool on) { on_[static_cast<std::size_t>(l)] = on; }
  void toggle(Layer l) { set(l, !(*this)[l]); }
  bool operator==(const Layers&) const = default;
  // "scene,frames,..." of the layers on ("" when none).
  std::string names() const;

 private:
  std::array<bool, kLayerCount> on_;
};

// Parses "all", "none" or a comma-separated list of layer names (exactly those on); false on an
// unknown name (*error names it).
bool parse_layers(std::string_view s, Layers* out, std::string* error);

}  // namespace echosight::headset
