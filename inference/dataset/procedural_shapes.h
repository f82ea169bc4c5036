#pragma once
// Parametrically varied airplanes and ships as part-labelled triangle meshes (the seed paper's
// "Datasets" use PASCAL 3D+ airplanes and ship STLs; we generate them so the set is open and
// as large as wanted). Object frame: x forward (nose / bow), y left, z up, the lowest point of
// the object at z = 0, metres at the scale of the tank models (0.15 - 0.30 m long).
//
// Airplane: body (spindle), two wings (tapered, swept, dihedral, low/mid/high), tail (two
// horizontal stabilisers and a fin), 2 or 4 engines (nacelles under the wings).
// Ship: hull (rounded bottom below a vertical side wall), deck (flat plate on the hull),
// superstructure (a bridge block, optionally a second cabin, a funnel and a mast).
// `edge` is the target triangle size in metres: it sets how many centroid points a shape has.
#include "inference/dataset/dataset_rng.h"
#include "inference/dataset/labelled_mesh.h"

namespace echosight::seg {

enum class ObjectFamily : std::uint8_t { kAirplane = 0, kShip = 1 };

LabelledMesh random_airplane(DatasetRng& rng, float edge);
LabelledMesh random_ship(DatasetRng& rng, float edge);

}  // namespace echosight::seg
