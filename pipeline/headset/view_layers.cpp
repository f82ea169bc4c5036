#include "pipeline/headset/view_layers.h"

namespace echosight::headset {

std::string Layers::names() const {
  std::string s;
  for (int i = 0; i < kLayerCount; ++i)
    if ((*this)[static_cast<Layer>(i)])
      s += (s.empty() ? "" : ",") + std::string(kLayerInfo[i].name);
  return s;
}

bool parse_layers(std::string_view s, Layers* out, std::string* error) {
  Layers l;
  if (s == "all") {
    *out = l;
    return true;
  }
  for (int i = 0; i < kLayerCount; ++i) l.set(static_cast<Layer>(i), false);
  if (s == "none") {
    *out = l;
    return true;
  }
  while (!s.empty()) {
    const std::size_t comma = s.find(',');
    const std::string_view name = s.substr(0, comma);
    bool found = false;
    for (int i = 0; i < kLayerCount; ++i)
      if (name == kLayerInfo[i].name) l.set(static_cast<Layer>(i), true), found = true;
    if (!found) {
      *error = "unknown layer '" + std::string(name) + "'";
      return false;
    }
    if (comma == std::string_view::npos) break;
    s.remove_prefix(comma + 1);
  }
  *out = l;
  return true;
}

}  // namespace echosight::headset
