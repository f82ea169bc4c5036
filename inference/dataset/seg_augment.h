#pragma once
// Training-time augmentation for two faults of the scan path that the generator's clouds lack
// (issue #26 item 2, docs/segmentation.md "Augmentation for the scanner's faults"):
//  - sweep gaps: a slab of the object that no pass of the probe saw, or where the echo filter
//    kept nothing (a pass spaced too wide, a stretch of turbid water);
//  - floating echoes: isolated returns from particles in the water column, which survive the
//    evidence map near the object and are 'none'.
// One function draws one training sample from a dataset cloud; it is torch-free so that the
// sanitizer suites test it, and deterministic for a DatasetRng state. Not on any hot path.
#include <cstddef>
#include <cstdint>

#include "inference/dataset/dataset_file.h"
#include "inference/dataset/dataset_rng.h"

namespace echosight::seg {

struct SegAugmentOptions {
  // Probability that a sample loses one slab: points within gap_width / 2 of a plane whose
  // normal is a random horizontal direction (the passes run horizontally) and which passes
  // through one of the cloud's points, drawn at random.
  double gap_probability = 0;
  double gap_width = 0.15;  // normalised units (a cloud fits the unit sphere)
  // Fraction of the sample's points replaced by floating echoes: uniform in the cloud's
  // axis-aligned box, labelled none.
  double outlier_fraction = 0;
  bool active() const { return gap_probability > 0 || outlier_fraction > 0; }
};

// The options' errors, naming the flag ("--gap-prob 1.5: ..."); empty when they are valid.
const char* seg_augment_error(const SegAugmentOptions& o);

struct SegAugmentCounts {
  std::size_t gap_dropped = 0;  // cloud points inside the slab (0: no gap this time)
  std::size_t outliers = 0;     // sample points replaced by floating echoes
};

// Writes one sample of `points` points of `s` to xyz_out (points * 3, interleaved) and
// labels_out: the slab's points left out (with gap_probability; not when fewer than a quarter
// of the cloud would remain), then `points` of the remaining points drawn without replacement
// (with replacement where fewer remain), then round(outlier_fraction * points) of them, at
// random, replaced by floating echoes.
SegAugmentCounts augment_seg_sample(const DatasetSample& s, std::size_t points,
                                    const SegAugmentOptions& o, DatasetRng& rng, float* xyz_out,
                                    std::uint8_t* labels_out);

}  // namespace echosight::seg
