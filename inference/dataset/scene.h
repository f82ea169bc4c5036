#pragma once
// One training scene: a procedural (or loaded) object lying on a patch of seabed with clutter and
// noise, in one of the augmentation variants, sampled to a fixed-size normalised cloud.
//
// Scene (metres, z up, seabed at z ~ 0): the object's triangle centroids, turned to a random
// heading (ships also rolled up to 20 deg, as wrecks lie) and resting on the bed; a gravel bed
// (label none) within `margin` (3 - 8 % of its length) of the object's footprint (what a
// region-of-interest crop around the object keeps); 0 - 5 rocks (none); uniform noise points (none,
// 0.2 - 1 % of the scene: FPS picks isolated points first, so even these are a few % of the sampled
// cloud); Gaussian coordinate noise on everything (sigma 0.3 - 1 % of the object length). Variants:
// complete; sliced (the object cut by a random plane through its centroid, one half kept); one-side
// (what a sonar 35 - 80 deg above the horizon sees: hidden points removed); buried (the object sunk
// 20 - 50 % of its height into the bed).
#include <string>

#include "inference/dataset/dataset_rng.h"
#include "inference/dataset/labelled_mesh.h"
#include "inference/dataset/procedural_shapes.h"

namespace echosight::seg {

// kScan: not drawn here; a voxel cloud of a simulated scan (scan_samples.h).
enum class SceneVariant : std::uint8_t {
  kComplete = 0,
  kSliced = 1,
  kOneSide = 2,
  kBuried = 3,
  kScan = 4
};
std::string_view scene_variant_name(SceneVariant v) noexcept;

// The dense scene (thousands of points; no sampling yet).
LabelledCloud make_scene(const LabelledMesh& object, SceneVariant variant, DatasetRng& rng);

// A fixed-size network input: `points` points (FPS, first pick a random point), centred on their
// mean and scaled into the unit sphere; `centre` and `scale` undo that (metres = p * scale +
// centre).
struct SampledCloud {
  std::vector<float> xyz;            // points * 3, normalised
  std::vector<std::uint8_t> labels;  // points
  float centre[3] = {0, 0, 0};
  float scale = 1;
};
// False when the scene has fewer than `points` points.
bool sample_cloud(const LabelledCloud& scene, std::size_t points, DatasetRng& rng,
                  SampledCloud* out);

// Centres and scales `n` interleaved points in place (the normalisation the network was trained
// with; the inference worker applies the same to its region of interest).
void normalise_cloud(float* xyz, std::size_t n, float centre[3], float* scale) noexcept;

}  // namespace echosight::seg
