#pragma once
// What the airplane and ship layout mixes (airplane_layouts.h, ship_layouts.h) share: a list of
// named mixes behind a generator option whose first name, "classic", is the classic generator.
#include <string>
#include <vector>

namespace echosight::seg {

// "classic", then every mix's name.
template <class Mix>
std::vector<std::string> classic_and_mix_names(const std::vector<Mix>& mixes) {
  std::vector<std::string> names = {"classic"};
  for (const Mix& m : mixes) names.push_back(m.name);
  return names;
}

// The mix named `name`; else nullptr, and *error (when given) names it, `what` it is ("airplane
// mix") and the known names.
template <class Mix>
const Mix* find_named_mix(const std::vector<Mix>& mixes, const std::string& name, const char* what,
                          std::string* error) {
  for (const Mix& m : mixes)
    if (m.name == name) return &m;
  if (error) {
    std::string known;
    for (const std::string& n : classic_and_mix_names(mixes))
      known += (known.empty() ? "" : ", ") + n;
    *error = std::string("unknown ") + what + " \"" + name + "\" (known: " + known + ")";
  }
  return nullptr;
}

}  // namespace echosight::seg
