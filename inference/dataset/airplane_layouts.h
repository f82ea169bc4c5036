#pragma once
// Airplane layouts beyond the classic generator (issue #26 item 1): where the engines hang
// (under the wing, on pylons, on the rear fuselage, propeller nacelles on the leading edge), the
// tail (conventional, T, V, twin fins), where the wing sits (low, mid, high), and what years on
// the sea bed do (a part broken off, fouling). A family mix names which layouts a dataset draws,
// so a test split can hold layouts the training never saw.
//
// The classic generator (procedural_shapes.h random_airplane) is left as it is: the shipped
// weights' datasets are remade by their commands with the same draws. A layout airplane draws
// from its own rng stream in a fixed order, so a seed gives the same mesh.
//
// Labels: the pylons and propellers are engine (they are part of the power plant, as in the
// part-labelled airplane collections); fouling takes the label of the part it grows on.
#include <string>
#include <vector>

#include "inference/dataset/dataset_rng.h"
#include "inference/dataset/labelled_mesh.h"

namespace echosight::seg {

enum class EngineMount : std::uint8_t { kUnderWing, kPylon, kRearFuselage, kPropeller };
enum class TailKind : std::uint8_t { kConventional, kT, kV, kTwin };
enum class WingHeight : std::uint8_t { kLow, kMid, kHigh };
enum class Damage : std::uint8_t { kNone, kWingTip, kFin, kEngine };

const char* engine_mount_name(EngineMount m);
const char* tail_kind_name(TailKind t);
const char* wing_height_name(WingHeight w);
const char* damage_name(Damage d);

struct AirplaneLayout {
  EngineMount engines = EngineMount::kUnderWing;
  int engines_per_side = 1;  // 1, or 2 (four engines; the rear fuselage carries 1 a side)
  TailKind tail = TailKind::kConventional;
  WingHeight wing = WingHeight::kMid;
  Damage damage = Damage::kNone;  // kWingTip: one wing ends short; kFin: the fin is gone;
                                  // kEngine: one engine is gone
  int fouling_lumps = 0;          // lumps of growth over the surface
};

// Which layouts random_layout draws (each list uniformly), and how often.
struct AirplaneMix {
  std::string name;
  std::vector<EngineMount> engines;
  std::vector<TailKind> tails;
  std::vector<WingHeight> wings;
  // Which (engines, wing, tail) families the mix keeps: every one of its lists' combinations,
  // only the held-out ones (held_out_family), or every one but those.
  enum class Families : std::uint8_t { kAll, kHeldOut, kTrain };
  Families families = Families::kAll;
  double four_engines = 0.3;  // chance of 2 a side where the mount allows it
  double damaged = 0.15;      // chance of one Damage (uniform over the three)
  double fouled = 0.15;       // chance of 10-40 lumps
};

// A family is one (engines, wing, tail) combination: 4 x 3 x 4 = 48 of them. The held-out
// families are 12 of them, one tail for each (engines, wing) pair, chosen so that every kind
// is in 3 (tails, engines) or 4 (wings) held-out families and in the training ones too: a
// model trained on the other 36 has seen every part kind, never these airplanes.
bool held_out_family(EngineMount e, WingHeight w, TailKind t);
// The named mixes: "seen" (under-wing and pylon engines, conventional and T tails, low and mid
// wings: what a model is trained on), "unseen" (rear-fuselage and propeller engines, V and twin
// tails, high wings: none of seen's kinds, for a test split of a family mix the training never
// saw), "all", "train_families" (the 36 families that are not held out) and
// "held_out_families" (the other 12). Any other name: nullptr, and *error names it and the
// known ones.
const AirplaneMix* find_airplane_mix(const std::string& name, std::string* error);
// Every name the generators' --airplanes takes: "classic", then the named mixes.
std::vector<std::string> airplane_mix_names();

AirplaneLayout random_layout(DatasetRng& rng, const AirplaneMix& mix);
// The airplane of a layout; sizes and angles drawn from rng as the classic generator's ranges.
LabelledMesh layout_airplane(DatasetRng& rng, float edge, const AirplaneLayout& layout);

// What the dataset generators draw for an airplane: the classic generator (random_airplane)
// when mix is nullptr (the name "classic"), else a layout of the mix.
LabelledMesh procedural_airplane(DatasetRng& rng, float edge, const AirplaneMix* mix);
// The mix of a generator option: nullptr for "classic" (error untouched), the named mix, or
// nullptr with *error set for an unknown name.
const AirplaneMix* airplane_mix_option(const std::string& name, std::string* error);

}  // namespace echosight::seg
