#pragma once
// The simulator's procedural target objects, built from exact-SDF primitives (sdf_primitive.h)
// in an object frame (x = nose / bow, y = left, z = up, origin on the bottom under the middle)
// and placed in the base frame by `object_to_base`.
//
// Airplane (airliner-like, 0.175 m nose to tail at scale 1): fuselage = capsule + round-cone tail
// (body), two swept wings with dihedral (wing), fin and tailplane (tail), two engines under the
// wings (engine). The wings sit mid-fuselage, about 5 mm above the bottom, so the bed below
// them lies in their acoustic shadow.
// Ship: round-box hull with a round-cone bow (hull, 5), a deck plate on it (deck, 6), the
// superstructure (7) and a funnel (8).
//
// Contract: plain functions, called once while building the Scene (they allocate).
#include <Eigen/Geometry>
#include <cstdint>
#include <vector>

#include "pipeline/sim/sdf_primitive.h"

namespace echosight {

// Part labels of the ground truth (the PointNet airplane classes; 0 = bed, walls, nothing).
enum PartLabel : std::uint8_t {
  kLabelNone = 0,
  kLabelBody = 1,
  kLabelWing = 2,
  kLabelTail = 3,
  kLabelEngine = 4,
  kLabelShip = 5,  // the ship's hull (name "hull"; "ship" also maps here)
  kLabelHull = 5,
  kLabelDeck = 6,
  kLabelSuperstructure = 7,
  kLabelFunnel = 8,
};
constexpr int kPartLabelCount = 9;
const char* part_label_name(int label);

// Appends the airplane's primitives; `length_m` is nose to tail.
void add_airplane(const Eigen::Isometry3d& object_to_base, double length_m,
                  std::vector<SdfPrimitive>* out);
// Appends the ship's primitives; `length_m` is bow to stern.
void add_ship(const Eigen::Isometry3d& object_to_base, double length_m,
              std::vector<SdfPrimitive>* out);

}  // namespace echosight
