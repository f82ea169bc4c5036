#include "inference/seg_classes.h"

#include <array>
#include <cctype>
#include <string>

namespace echosight::seg {

namespace {
constexpr std::array<std::string_view, kSegClassCount> kNames = {
    "none", "body", "wing", "tail", "engine", "hull", "deck", "superstructure"};

struct Synonym {
  std::string_view name;
  SegClass cls;
};
constexpr std::array<Synonym, 12> kSynonyms = {{{"fuselage", SegClass::kBody},
                                                {"stabilizer", SegClass::kTail},
                                                {"stabiliser", SegClass::kTail},
                                                {"fin", SegClass::kTail},
                                                {"nacelle", SegClass::kEngine},
                                                {"cabin", SegClass::kSuperstructure},
                                                {"bridge", SegClass::kSuperstructure},
                                                {"funnel", SegClass::kSuperstructure},
                                                {"mast", SegClass::kSuperstructure},
                                                {"seabed", SegClass::kNone},
                                                {"background", SegClass::kNone},
                                                {"clutter", SegClass::kNone}}};
}  // namespace

std::string_view seg_class_name(int c) noexcept {
  if (c < 0 || c >= kSegClassCount) return "?";
  return kNames[static_cast<std::size_t>(c)];
}

int seg_class_from_name(std::string_view name) noexcept {
  std::string lower(name.size(), ' ');
  for (std::size_t i = 0; i < name.size(); ++i)
    lower[i] = static_cast<char>(std::tolower(static_cast<unsigned char>(name[i])));
  for (int c = 0; c < kSegClassCount; ++c)
    if (lower == kNames[static_cast<std::size_t>(c)]) return c;
  for (const Synonym& s : kSynonyms)
    if (lower == s.name) return static_cast<int>(s.cls);
  return -1;
}

}  // namespace echosight::seg
