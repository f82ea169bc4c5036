#include "pipeline/voxel/voxel_labels.h"

#include <algorithm>

#include "pipeline/runtime/key_mix.h"

namespace echosight {

VoxelLabels::VoxelLabels(std::size_t max_labels) : max_(max_labels) {
  std::size_t n = 16;
  while (n < 2 * max_labels) n <<= 1;
  slots_.assign(n, Slot{0, 0, 0});
  mask_ = n - 1;
}

void VoxelLabels::assign(const std::uint64_t* keys, const std::uint8_t* labels,
                         std::size_t n) noexcept {
  if (++generation_ == 0) {  // wrapped: the old stamps would look current
    for (Slot& s : slots_) s.generation = 0;
    generation_ = 1;
  }
  size_ = 0;
  n = std::min(n, max_);
  for (std::size_t i = 0; i < n; ++i) {
    std::size_t at = mix_key(keys[i]) & mask_;
    while (slots_[at].generation == generation_ && slots_[at].key != keys[i]) at = (at + 1) & mask_;
    if (slots_[at].generation != generation_) ++size_;
    slots_[at] = Slot{keys[i], generation_, labels[i]};
  }
}

std::uint8_t VoxelLabels::label_of(std::uint64_t key) const noexcept {
  if (size_ == 0) return 0;
  for (std::size_t at = mix_key(key) & mask_;; at = (at + 1) & mask_) {
    const Slot& s = slots_[at];
    if (s.generation != generation_) return 0;
    if (s.key == key) return s.label;
  }
}

}  // namespace echosight
