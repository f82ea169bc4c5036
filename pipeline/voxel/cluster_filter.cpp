#include "pipeline/voxel/cluster_filter.h"

#include <stdexcept>

namespace echosight {
namespace {

constexpr std::uint64_t kFree = ~std::uint64_t{0};

inline std::size_t slot_of(std::uint64_t key, std::size_t mask) noexcept {
  key ^= key >> 33;
  key *= 0xff51afd7ed558ccdULL;
  key ^= key >> 33;
  return static_cast<std::size_t>(key) & mask;
}

}  // namespace

ClusterFilter::ClusterFilter(std::size_t max_voxels, const ClusterCue& cue)
    : max_(max_voxels), cue_(cue) {
  if (cue.min_cluster < 1) throw std::invalid_argument("voxel.occupancy.min_cluster must be >= 1");
  if (cue.min_persistent < 0)
    throw std::invalid_argument("voxel.occupancy.min_persistent must be >= 0");
  if (cue.persistent_frames < 1)
    throw std::invalid_argument("voxel.occupancy.persistent_frames must be >= 1");
  kept_.reset(new std::uint32_t[max_voxels + 1]);
  source_.reset(new std::uint32_t[max_voxels + 1]);
  if (!cue.on()) return;  // off: no tables (about 64 B per voxel of capacity)
  std::size_t slots = 16;
  while (slots < 2 * max_voxels) slots <<= 1;  // load <= 0.5: short probes
  mask_ = slots - 1;
  table_keys_.reset(new std::uint64_t[slots]);
  for (std::size_t i = 0; i < slots; ++i) table_keys_[i] = kFree;
  table_idx_.reset(new std::uint32_t[slots]);
  used_.reset(new std::uint32_t[max_voxels + 1]);
  keys_.reset(new std::uint64_t[max_voxels + 1]);
  parent_.reset(new std::uint32_t[max_voxels + 1]);
  size_.reset(new std::uint32_t[max_voxels + 1]);
  persistent_.reset(new std::uint32_t[max_voxels + 1]);
}

std::uint32_t ClusterFilter::find(std::uint32_t a) noexcept {
  while (parent_[a] != a) {
    parent_[a] = parent_[parent_[a]];  // path halving
    a = parent_[a];
  }
  return a;
}

template <class VoxelAt>
std::size_t ClusterFilter::run(std::size_t n, VoxelAt voxel_at,
                               const std::uint32_t* source_index) noexcept {
  if (n > max_) n = max_;
  left_out_ = left_out_transient_ = 0;
  const auto persistent_frames = static_cast<std::uint32_t>(cue_.persistent_frames);
  if (!cue_.on()) {  // also: the tables were never allocated
    for (std::size_t i = 0; i < n; ++i)
      kept_[i] = source_index ? source_index[i] : static_cast<std::uint32_t>(i);
    return n;
  }
  for (std::size_t i = 0; i < n; ++i) {
    const Voxel& v = voxel_at(i);
    const std::uint64_t k = v.key;
    keys_[i] = k;
    parent_[i] = static_cast<std::uint32_t>(i);
    size_[i] = 1;
    persistent_[i] = v.last_frame - v.first_frame >= persistent_frames ? 1u : 0u;
    std::size_t s = slot_of(k, mask_);
    while (table_keys_[s] != kFree && table_keys_[s] != k) s = (s + 1) & mask_;
    if (table_keys_[s] == kFree) {
      table_keys_[s] = k;
      used_[i] = static_cast<std::uint32_t>(s);
    } else {
      used_[i] = static_cast<std::uint32_t>(s);  // a duplicate key: joins the first one's
    }
    table_idx_[s] = static_cast<std::uint32_t>(i);
  }
  // Union with the 13 neighbours that come "after" in (dz, dy, dx) order: each pair once.
  for (std::size_t i = 0; i < n; ++i) {
    std::int64_t x, y, z;
    VoxelHash::unpack_key(keys_[i], &x, &y, &z);
    for (int dz = 0; dz <= 1; ++dz)
      for (int dy = dz ? -1 : 0; dy <= 1; ++dy)
        for (int dx = (dz || dy) ? -1 : 1; dx <= 1; ++dx) {
          std::uint64_t nk;
          if (!VoxelHash::pack_key(x + dx, y + dy, z + dz, &nk)) continue;
          std::size_t s = slot_of(nk, mask_);
          while (table_keys_[s] != kFree && table_keys_[s] != nk) s = (s + 1) & mask_;
          if (table_keys_[s] == kFree) continue;
          const std::uint32_t a = find(static_cast<std::uint32_t>(i)), b = find(table_idx_[s]);
          if (a == b) continue;
          const bool a_big = size_[a] >= size_[b];
          const std::uint32_t root = a_big ? a : b, child = a_big ? b : a;
          parent_[child] = root;
          size_[root] += size_[child];
          persistent_[root] += persistent_[child];
        }
  }
  std::size_t m = 0;
  const auto min_size = static_cast<std::uint32_t>(cue_.min_cluster);
  const auto min_persistent = static_cast<std::uint32_t>(cue_.min_persistent);
  for (std::size_t i = 0; i < n; ++i) {
    const std::uint32_t r = find(static_cast<std::uint32_t>(i));
    if (size_[r] < min_size) {
      ++left_out_;
    } else if (persistent_[r] < min_persistent) {
      ++left_out_;
      ++left_out_transient_;
    } else {
      kept_[m++] = source_index ? source_index[i] : static_cast<std::uint32_t>(i);
    }
  }
  for (std::size_t i = 0; i < n; ++i) table_keys_[used_[i]] = kFree;
  return m;
}

std::size_t ClusterFilter::apply(const Voxel* voxels, std::size_t n) noexcept {
  return run(
      n, [voxels](std::size_t i) -> const Voxel& { return voxels[i]; }, nullptr);
}

std::size_t ClusterFilter::apply_output(const Voxel* voxels, std::size_t n,
                                        const VoxelHash& map) noexcept {
  std::size_t m = 0;
  for (std::size_t i = 0; i < n && m < max_; ++i)
    if (map.is_output(voxels[i])) source_[m++] = static_cast<std::uint32_t>(i);
  return run(
      m, [voxels, this](std::size_t i) -> const Voxel& { return voxels[source_[i]]; },
      source_.get());
}

std::size_t ClusterFilter::apply_map(const VoxelHash& map) noexcept {
  std::size_t n = 0;
  for (std::size_t i = 0; i < map.size() && n < max_; ++i)
    if (map.is_output(map.stored(i))) source_[n++] = static_cast<std::uint32_t>(i);
  return run(
      n, [&map, this](std::size_t i) -> const Voxel& { return map.stored(source_[i]); },
      source_.get());
}

}  // namespace echosight
