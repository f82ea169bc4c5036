#pragma once
// The 64-bit finaliser of MurmurHash3 (fmix64): spreads a packed voxel key over all bits, so the
// tables keyed by voxel or cell (the map, the cluster filter's, the labels by key, the health
// monitor's cells) probe short runs.
#include <cstdint>

namespace echosight {

inline std::uint64_t mix_key(std::uint64_t k) noexcept {
  k ^= k >> 33;
  k *= 0xff51afd7ed558ccdULL;
  k ^= k >> 33;
  k *= 0xc4ceb9fe1a85ec53ULL;
  k ^= k >> 33;
  return k;
}

}  // namespace echosight
