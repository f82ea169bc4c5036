#include "pipeline/voxel/voxel_hash.h"

#include <sys/mman.h>

#include <cmath>
#include <cstdlib>
#include <memory>
#include <new>
#include <stdexcept>
#include <string>

#include "pipeline/runtime/key_mix.h"

namespace echosight {
namespace {

constexpr int kBits = 21;
constexpr std::int64_t kLimit = std::int64_t{1} << (kBits - 1);
constexpr std::uint64_t kMask = (std::uint64_t{1} << kBits) - 1;

// Home slot of a voxel: the 4x4x4 block it belongs to picks a 64-slot region (hashed), its
// place in the block the slot within it. A scan streams points along surfaces, so consecutive
// inserts land in the same few regions, i.e. the same cache lines, instead of one random line
// of a table far larger than the caches per point.
constexpr std::uint64_t kLocalBits = 3ULL | (3ULL << kBits) | (3ULL << (2 * kBits));
inline std::size_t home_slot(std::uint64_t key, std::size_t mask) noexcept {
  const std::uint64_t local =
      (key & 3) | ((key >> kBits) & 3) << 2 | ((key >> (2 * kBits)) & 3) << 4;
  return static_cast<std::size_t>((mix_key(key & ~kLocalBits) << 6) | local) & mask;
}

// floor() of a float known to lie in (-2e6, 2e6), as an integer: truncation, then one down for
// negative non-integers. The same value as std::floor, without its libm call (x86-64's baseline
// has no SSE4.1 round instruction), which was a third of an insert's arithmetic.
inline std::int64_t floor_to_int(float f) noexcept {
  const auto t = static_cast<std::int64_t>(f);
  return t - static_cast<std::int64_t>(f < static_cast<float>(t));
}

inline bool key_of(float x, float y, float z, float inv, std::uint64_t* key) noexcept {
  const float fx = x * inv, fy = y * inv, fz = z * inv;
  // The float range check first: casting a NaN or huge float to int64 is undefined.
  if (!(std::fabs(fx) < 2e6f && std::fabs(fy) < 2e6f && std::fabs(fz) < 2e6f)) return false;
  return VoxelHash::pack_key(floor_to_int(fx), floor_to_int(fy), floor_to_int(fz), key);
}

}  // namespace

float Voxel::confidence() const { return 1.0f / (1.0f + std::exp(-log_odds)); }

VoxelHash::VoxelHash(std::size_t capacity, double voxel_size_m, double max_load_factor,
                     const OccupancyParams& occupancy)
    : occ_(occupancy) {
  if (capacity < 16 || capacity > (std::size_t{1} << 31))
    throw std::invalid_argument("voxel.capacity must be in [16, 2^31]");
  if (!(voxel_size_m > 0) || !std::isfinite(voxel_size_m))
    throw std::invalid_argument("voxel.size_m must be positive");
  if (!(max_load_factor > 0 && max_load_factor <= 0.95))
    throw std::invalid_argument("voxel.max_load_factor must be in (0, 0.95]");
  if (!(occ_.clamp_min < occ_.clamp_max) || !(occ_.hit > 0) || !(occ_.miss < 0) ||
      !std::isfinite(occ_.clamp_min) || !std::isfinite(occ_.clamp_max))
    throw std::invalid_argument(
        "voxel.occupancy: needs hit > 0, miss < 0 and clamp_min < clamp_max (finite)");
  capacity_ = 1;
  while (capacity_ < capacity) capacity_ <<= 1;
  mask_ = capacity_ - 1;
  max_voxels_ = static_cast<std::size_t>(max_load_factor * static_cast<double>(capacity_));
  voxel_size_ = voxel_size_m;
  inv_voxel_size_ = static_cast<float>(1.0 / voxel_size_m);
  // The table is far larger than the TLB reaches with 4 KB pages: back it with 2 MB pages
  // where the kernel allows (transparent huge pages in madvise mode), allocated once here.
  const std::size_t bytes = capacity_ * sizeof(Voxel);
  const std::size_t huge = std::size_t{2} << 20;
  void* mem = std::aligned_alloc(huge, (bytes + huge - 1) / huge * huge);
  if (mem == nullptr) throw std::bad_alloc();
  madvise(mem, (bytes + huge - 1) / huge * huge, MADV_HUGEPAGE);  // a hint: failure is harmless
  slots_ = static_cast<Voxel*>(mem);
  std::uninitialized_default_construct_n(slots_, capacity_);
  table_.reset(slots_);
  order_.reset(new std::uint32_t[max_voxels_ + 1]);
  // Twice as many block bits as voxels fit: mostly one block per bit (64 KiB per 2^19 voxels).
  std::size_t bits = 64;
  while (bits < 2 * max_voxels_) bits <<= 1;
  block_mask_ = bits - 1;
  block_bits_.reset(new std::uint64_t[bits / 64]());
  for (std::size_t i = 0; i < capacity_; ++i) slots_[i].key = kEmptyKey;
}

bool VoxelHash::pack_key(std::int64_t ix, std::int64_t iy, std::int64_t iz,
                         std::uint64_t* key) noexcept {
  if (ix < -kLimit || ix >= kLimit || iy < -kLimit || iy >= kLimit || iz < -kLimit || iz >= kLimit)
    return false;
  *key = (static_cast<std::uint64_t>(ix) & kMask) |
         ((static_cast<std::uint64_t>(iy) & kMask) << kBits) |
         ((static_cast<std::uint64_t>(iz) & kMask) << (2 * kBits));
  return true;
}

void VoxelHash::unpack_key(std::uint64_t key, std::int64_t* ix, std::int64_t* iy,
                           std::int64_t* iz) noexcept {
  auto sext = [](std::uint64_t v) {
    return static_cast<std::int64_t>(v << (64 - kBits)) >> (64 - kBits);
  };
  *ix = sext(key & kMask);
  *iy = sext((key >> kBits) & kMask);
  *iz = sext((key >> (2 * kBits)) & kMask);
}

VoxelHash::Insert VoxelHash::insert(float x, float y, float z, float intensity,
                                    std::uint32_t frame) noexcept {
  std::uint64_t key;
  if (!key_of(x, y, z, inv_voxel_size_, &key)) {
    ++out_of_range_;
    return Insert::kOutOfRange;
  }
  float log_odds;
  return insert_at(key, home_slot(key, mask_), x, y, z, intensity, frame, &log_odds);
}

void VoxelHash::mark_block(std::uint64_t key) noexcept {
  std::int64_t ix, iy, iz;
  unpack_key(key, &ix, &iy, &iz);
  const std::uint64_t b =
      block_bit(static_cast<std::uint64_t>(ix >> 2), static_cast<std::uint64_t>(iy >> 2),
                static_cast<std::uint64_t>(iz >> 2));
  block_bits_[b >> 6] |= std::uint64_t{1} << (b & 63);
}

inline void VoxelHash::add_evidence(Voxel* v, float delta) noexcept {
  const bool was = v->log_odds >= occ_.threshold;
  float l = v->log_odds + delta;
  l = l < occ_.clamp_min ? occ_.clamp_min : (l > occ_.clamp_max ? occ_.clamp_max : l);
  v->log_odds = l;
  const bool now = l >= occ_.threshold;
  if (was == now) return;
  if (now) {
    ++output_;
    ++confirmed_;
  } else {
    --output_;
    ++faded_;
  }
}

bool VoxelHash::apply_miss(Voxel* v, std::uint32_t frame) noexcept {
  if (v->last_frame == frame || v->last_miss_frame == frame) return false;
  v->last_miss_frame = frame;
  add_evidence(v, occ_.miss);
  return true;
}

Voxel* VoxelHash::lookup(std::uint64_t key) noexcept {
  std::size_t i = home_slot(key, mask_);
  for (;;) {
    Voxel& v = slots_[i];
    if (v.key == key) return &v;
    if (v.key == kEmptyKey) return nullptr;
    i = (i + 1) & mask_;
  }
}

inline VoxelHash::Insert VoxelHash::insert_at(std::uint64_t key, std::size_t i, float x, float y,
                                              float z, float intensity, std::uint32_t frame,
                                              float* log_odds) noexcept {
  for (;;) {
    Voxel& v = slots_[i];
    ++probes_;
    if (v.key == key) {
      const float inv_n = 1.0f / static_cast<float>(++v.count);  // one division, not three
      v.mean[0] += (x - v.mean[0]) * inv_n;
      v.mean[1] += (y - v.mean[1]) * inv_n;
      v.mean[2] += (z - v.mean[2]) * inv_n;
      v.intensity_sum += intensity;
      if (intensity > v.intensity_max) v.intensity_max = intensity;
      if (v.last_frame != frame) add_evidence(&v, occ_.hit);  // once per frame
      v.last_frame = frame;
      *log_odds = v.log_odds;
      return Insert::kUpdated;
    }
    if (v.key == kEmptyKey) {
      if (size_ >= max_voxels_) {
        ++refused_full_;
        *log_odds = occ_.clamp_min;
        return Insert::kRefusedFull;
      }
      v.key = key;
      v.mean[0] = x;
      v.mean[1] = y;
      v.mean[2] = z;
      v.count = 1;
      v.intensity_sum = intensity;
      v.intensity_max = intensity;
      v.first_frame = v.last_frame = frame;
      v.last_miss_frame = ~0u;
      v.log_odds = occ_.hit < occ_.clamp_max ? occ_.hit : occ_.clamp_max;  // from p = 0.5
      if (v.log_odds >= occ_.threshold) {
        ++output_;
        ++confirmed_;
      }
      *log_odds = v.log_odds;
      order_[size_++] = static_cast<std::uint32_t>(i);
      mark_block(key);
      return Insert::kNew;
    }
    i = (i + 1) & mask_;
  }
}

VoxelHash::BatchCounts VoxelHash::insert_batch(PointXYZI* points, std::uint32_t n,
                                               std::uint32_t frame) noexcept {
  // Software pipeline: the key and home slot of point j + kAhead are computed and its slot
  // prefetched while point j is inserted, so a steady kAhead cache misses are in flight instead
  // of one behind the other (a sweep meets most voxels cold: each is revisited only by the
  // next pass).
  constexpr std::uint32_t kAhead = 16;  // power of two
  struct Pending {
    std::uint64_t key;
    std::size_t home;
    bool ok;
  };
  Pending ahead[kAhead];
  const auto prepare = [&](std::uint32_t j) noexcept {
    Pending& q = ahead[j & (kAhead - 1)];
    const PointXYZI& p = points[j];
    q.ok = key_of(p.x, p.y, p.z, inv_voxel_size_, &q.key);
    if (!q.ok) return;
    q.home = home_slot(q.key, mask_);
    __builtin_prefetch(&slots_[q.home], 1, 1);
  };
  BatchCounts c;
  for (std::uint32_t j = 0; j < n && j < kAhead; ++j) prepare(j);
  for (std::uint32_t j = 0; j < n; ++j) {
    const Pending q = ahead[j & (kAhead - 1)];
    if (j + kAhead < n) prepare(j + kAhead);
    PointXYZI& p = points[j];
    if (!q.ok) {
      ++out_of_range_;
      ++c.out_of_range;
      p.confidence = 0;
      continue;
    }
    float log_odds;
    const Insert r = insert_at(q.key, q.home, p.x, p.y, p.z, p.intensity, frame, &log_odds);
    p.confidence = r == Insert::kRefusedFull ? 0.0f : 1.0f / (1.0f + std::exp(-log_odds));
    switch (r) {
      case Insert::kNew:
        ++c.added;
        break;
      case Insert::kUpdated:
        ++c.updated;
        break;
      case Insert::kRefusedFull:
        ++c.refused_full;
        break;
      case Insert::kOutOfRange:
        ++c.out_of_range;
        break;
    }
  }
  return c;
}

const Voxel* VoxelHash::find(float x, float y, float z) const noexcept {
  std::uint64_t key;
  if (!key_of(x, y, z, inv_voxel_size_, &key)) return nullptr;
  std::size_t i = home_slot(key, mask_);
  for (;;) {
    const Voxel& v = slots_[i];
    if (v.key == key) return &v;
    if (v.key == kEmptyKey) return nullptr;
    i = (i + 1) & mask_;
  }
}

std::size_t VoxelHash::copy_all_to(Voxel* dst) const noexcept {
  for (std::size_t i = 0; i < size_; ++i) dst[i] = slots_[order_[i]];
  return size_;
}

bool VoxelHash::restore(const Voxel& r) noexcept {
  if (r.key == kEmptyKey) return false;
  for (std::size_t i = home_slot(r.key, mask_);; i = (i + 1) & mask_) {
    Voxel& v = slots_[i];
    if (v.key == r.key) return false;
    if (v.key != kEmptyKey) continue;
    if (size_ >= max_voxels_) return false;
    v = r;
    order_[size_++] = static_cast<std::uint32_t>(i);
    mark_block(r.key);
    if (is_output(v)) ++output_;
    return true;
  }
}

std::size_t VoxelHash::copy_to(Voxel* dst) const noexcept {
  std::size_t n = 0;
  for (std::size_t i = 0; i < size_; ++i) {
    const Voxel& v = slots_[order_[i]];
    if (is_output(v)) dst[n++] = v;
  }
  return n;
}

}  // namespace echosight
