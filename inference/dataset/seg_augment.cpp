#include "inference/dataset/seg_augment.h"

#include <algorithm>
#include <cmath>
#include <vector>

#include "inference/seg_classes.h"

namespace echosight::seg {
namespace {
// A partial Fisher-Yates shuffle: v's first `count` entries become a uniform draw without
// replacement from all of v.
void shuffle_prefix(std::vector<std::uint32_t>& v, std::size_t count, DatasetRng& rng) {
  for (std::size_t i = 0; i < count; ++i) {
    const std::size_t j =
        i + std::min(v.size() - i - 1, static_cast<std::size_t>(rng.unit() * (v.size() - i)));
    std::swap(v[i], v[j]);
  }
}
}  // namespace

const char* seg_augment_error(const SegAugmentOptions& o) {
  if (!(o.gap_probability >= 0 && o.gap_probability <= 1))
    return "--gap-prob: a probability, in [0, 1]";
  if (!(o.gap_width > 0 && o.gap_width < 2))
    return "--gap-width: a slab width in normalised units, in (0, 2)";
  if (!(o.outlier_fraction >= 0 && o.outlier_fraction < 0.5))
    return "--outliers: a fraction of the points, in [0, 0.5)";
  return "";
}

SegAugmentCounts augment_seg_sample(const DatasetSample& s, std::size_t points,
                                    const SegAugmentOptions& o, DatasetRng& rng, float* xyz_out,
                                    std::uint8_t* labels_out) {
  SegAugmentCounts c;
  const std::size_t n = s.labels.size();
  if (n == 0 || points == 0) return c;
  std::vector<std::uint32_t> kept;
  kept.reserve(n);
  if (o.gap_probability > 0 && rng.chance(o.gap_probability)) {
    const double a = 6.283185307179586 * rng.unit();
    const float nx = static_cast<float>(std::cos(a)), ny = static_cast<float>(std::sin(a));
    const std::size_t through = std::min(n - 1, static_cast<std::size_t>(rng.unit() * n));
    const float d0 = nx * s.xyz[3 * through] + ny * s.xyz[3 * through + 1];
    const auto half = static_cast<float>(o.gap_width / 2);
    for (std::size_t i = 0; i < n; ++i)
      if (std::fabs(nx * s.xyz[3 * i] + ny * s.xyz[3 * i + 1] - d0) > half)
        kept.push_back(static_cast<std::uint32_t>(i));
    if (kept.size() * 4 < n)
      kept.clear();  // too much gone: this sample keeps its cloud
    else
      c.gap_dropped = n - kept.size();
  }
  if (kept.empty())
    for (std::size_t i = 0; i < n; ++i) kept.push_back(static_cast<std::uint32_t>(i));
  const std::size_t distinct = std::min(points, kept.size());
  shuffle_prefix(kept, distinct, rng);
  for (std::size_t p = 0; p < points; ++p) {
    const std::uint32_t k =
        p < distinct
            ? kept[p]
            : kept[std::min(kept.size() - 1, static_cast<std::size_t>(rng.unit() * kept.size()))];
    std::copy_n(&s.xyz[3 * k], 3, xyz_out + 3 * p);
    labels_out[p] = s.labels[k];
  }
  c.outliers =
      static_cast<std::size_t>(std::lround(o.outlier_fraction * static_cast<double>(points)));
  if (c.outliers > 0) {
    float lo[3] = {s.xyz[0], s.xyz[1], s.xyz[2]}, hi[3] = {lo[0], lo[1], lo[2]};
    for (std::size_t i = 1; i < n; ++i)
      for (int d = 0; d < 3; ++d) {
        lo[d] = std::min(lo[d], s.xyz[3 * i + d]);
        hi[d] = std::max(hi[d], s.xyz[3 * i + d]);
      }
    // Which sample points become echoes: the first c.outliers of a shuffle of the slots.
    std::vector<std::uint32_t> slot(points);
    for (std::size_t p = 0; p < points; ++p) slot[p] = static_cast<std::uint32_t>(p);
    shuffle_prefix(slot, c.outliers, rng);
    for (std::size_t i = 0; i < c.outliers; ++i) {
      for (int d = 0; d < 3; ++d) xyz_out[3 * slot[i] + d] = rng.uniform(lo[d], hi[d]);
      labels_out[slot[i]] = static_cast<std::uint8_t>(SegClass::kNone);
    }
  }
  return c;
}

}  // namespace echosight::seg
