#pragma once
// Ship layouts beyond the classic generator (issue #26 item 1, "ships likewise"): the hull form
// (a round-bilged merchant hull, a deep-V motor boat, a flat-bottomed barge, a sailing yacht
// with a fin keel and rudder), where the bridge stands (aft as on tankers and bulk carriers,
// midships as on older cargo ships, forward as on trawlers and supply vessels), what the deck
// carries (nothing more, deck cranes, funnels, tall masts), and what the sea bed does to a
// wreck (broken in two, the bow gone, the bridge collapsed, lying on its side, fouled). A mix
// names which layouts a dataset draws, so a test split can hold ships the training never saw.
//
// The classic generator (procedural_shapes.h random_ship) is left as it is: the shipped
// weights' datasets are remade by their commands with the same draws. A layout ship draws its
// geometry first and the damage last, from its own rng stream in a fixed order, so a seed gives
// the same mesh and the same seed with and without damage gives the same ship.
//
// Labels: hull (below the deck line, keel and rudder included), deck, superstructure (bridge,
// cabins, funnels, masts, cranes); fouling takes the label of the part it grows on.
#include <string>
#include <vector>

#include "inference/dataset/dataset_rng.h"
#include "inference/dataset/labelled_mesh.h"

namespace echosight::seg {

enum class HullForm : std::uint8_t { kMerchant, kVHull, kBarge, kSailing };
enum class BridgePlace : std::uint8_t { kAft, kMidship, kForward };
enum class Topside : std::uint8_t { kPlain, kCranes, kFunnels, kMasts };
enum class ShipDamage : std::uint8_t { kNone, kBrokenInTwo, kBowGone, kBridgeGone };

const char* hull_form_name(HullForm h);
const char* bridge_place_name(BridgePlace b);
const char* topside_name(Topside t);
const char* ship_damage_name(ShipDamage d);

struct ShipLayout {
  HullForm hull = HullForm::kMerchant;
  BridgePlace bridge = BridgePlace::kMidship;
  Topside topside = Topside::kPlain;
  ShipDamage damage = ShipDamage::kNone;  // kBrokenInTwo: the fore part lies turned off the
                                          // aft part's line; kBowGone: the hull ends short of
                                          // its bow; kBridgeGone: a stump where the bridge was
  float heel_rad = 0;                     // lying on its side: roll about the length axis
  int fouling_lumps = 0;                  // lumps of growth over the surface
};

// Which layouts random_ship_layout draws (each list uniformly), and how often.
struct ShipMix {
  std::string name;
  std::vector<HullForm> hulls;
  std::vector<BridgePlace> bridges;
  std::vector<Topside> topsides;
  // As AirplaneMix::Families: every combination, only the held-out families, or all but those.
  enum class Families : std::uint8_t { kAll, kHeldOut, kTrain };
  Families families = Families::kAll;
  double damaged = 0.15;  // chance of one ShipDamage (uniform over the three)
  double heeled = 0.2;    // chance of lying on its side, 20-70 degrees
  double fouled = 0.15;   // chance of 10-40 lumps
};

// A family is one (hull, bridge, topside) combination: 4 x 3 x 4 = 48. The held-out families
// are 12 of them, one topside for each (hull, bridge) pair (the topside index is the sum of the
// other two modulo 4), so every hull form and topside is in 3 held-out families and every
// bridge place in 4, and in the training families too.
bool held_out_ship_family(HullForm h, BridgePlace b, Topside t);
// The named mixes: "seen" (merchant and V hulls, bridge aft or midships, plain or funnels),
// "unseen" (barges and sailing yachts, bridge forward, cranes or masts: none of seen's kinds),
// "all", "train_families" (the 36 families not held out) and "held_out_families" (the other
// 12). Any other name: nullptr, and *error names it and the known ones.
const ShipMix* find_ship_mix(const std::string& name, std::string* error);
// Every name the generators' --ships takes: "classic", then the named mixes.
std::vector<std::string> ship_mix_names();
// The mix of a generator option: nullptr for "classic" (error untouched), the named mix, or
// nullptr with *error set for an unknown name.
const ShipMix* ship_mix_option(const std::string& name, std::string* error);

ShipLayout random_ship_layout(DatasetRng& rng, const ShipMix& mix);
// The ship of a layout, 0.15-0.30 m long as the classic generator's.
LabelledMesh layout_ship(DatasetRng& rng, float edge, const ShipLayout& layout);

// What the dataset generators draw for a ship: the classic generator (random_ship) when mix is
// nullptr (the name "classic"), else a layout of the mix.
LabelledMesh procedural_ship(DatasetRng& rng, float edge, const ShipMix* mix);

}  // namespace echosight::seg
