#include "voxel/voxel_hash.h"

#include <cmath>
#include <stdexcept>
#include <string>

namespace echosight {
namespace {

constexpr int kBits = 21;
constexpr std::int64_t kLimit = std::int64_t{1} << (kBits - 1);
constexpr std::uint64_t kMask = (std::uint64_t{1} << kBits) - 1;

inline std::uint64_t mix(std::uint64_t k) noexcept {  // murmur3 fmix64
  k ^= k >> 33;
  k *= 0xff51afd7ed558ccdULL;
  k ^= k >> 33;
  k *= 0xc4ceb9fe1a85ec53ULL;
  k ^= k >> 33;
  return k;
}

}  // namespace

VoxelHash::VoxelHash(std::size_t capacity, double voxel_size_m, double max_load_factor) {
  if (capacity < 16 || capacity > (std::size_t{1} << 31))
    throw std::invalid_argument("voxel.capacity must be in [16, 2^31]");
  if (!(voxel_size_m > 0) || !std::isfinite(voxel_size_m))
    throw std::invalid_argument("voxel.size_m must be positive");
  if (!(max_load_factor > 0 && max_load_factor <= 0.95))
    throw std::invalid_argument("voxel.max_load_factor must be in (0, 0.95]");
  capacity_ = 1;
  while (capacity_ < capacity) capacity_ <<= 1;
  mask_ = capacity_ - 1;
  max_voxels_ = static_cast<std::size_t>(max_load_factor * static_cast<double>(capacity_));
  voxel_size_ = voxel_size_m;
  inv_voxel_size_ = static_cast<float>(1.0 / voxel_size_m);
  table_.reset(new Voxel[capacity_]);
  order_.reset(new std::uint32_t[max_voxels_ + 1]);
  for (std::size_t i = 0; i < capacity_; ++i) table_[i].key = kEmptyKey;
}

bool VoxelHash::pack_key(std::int64_t ix, std::int64_t iy, std::int64_t iz,
                         std::uint64_t* key) noexcept {
  if (ix < -kLimit || ix >= kLimit || iy < -kLimit || iy >= kLimit || iz < -kLimit || iz >= kLimit)
    return false;
  *key = (static_cast<std::uint64_t>(ix) & kMask) | ((static_cast<std::uint64_t>(iy) & kMask) << kBits) |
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
  const float fx = std::floor(x * inv_voxel_size_), fy = std::floor(y * inv_voxel_size_),
              fz = std::floor(z * inv_voxel_size_);
  std::uint64_t key;
  // The float range check first: casting a NaN or huge float to int64 is undefined.
  if (!(std::fabs(fx) < 2e6f && std::fabs(fy) < 2e6f && std::fabs(fz) < 2e6f) ||
      !pack_key(static_cast<std::int64_t>(fx), static_cast<std::int64_t>(fy),
                static_cast<std::int64_t>(fz), &key)) {
    ++out_of_range_;
    return Insert::kOutOfRange;
  }
  std::size_t i = mix(key) & mask_;
  for (;;) {
    Voxel& v = table_[i];
    ++probes_;
    if (v.key == key) {
      const float n = static_cast<float>(++v.count);
      v.mean[0] += (x - v.mean[0]) / n;
      v.mean[1] += (y - v.mean[1]) / n;
      v.mean[2] += (z - v.mean[2]) / n;
      v.intensity_sum += intensity;
      if (intensity > v.intensity_max) v.intensity_max = intensity;
      v.last_frame = frame;
      return Insert::kUpdated;
    }
    if (v.key == kEmptyKey) {
      if (size_ >= max_voxels_) {
        ++refused_full_;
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
      order_[size_++] = static_cast<std::uint32_t>(i);
      return Insert::kNew;
    }
    i = (i + 1) & mask_;
  }
}

const Voxel* VoxelHash::find(float x, float y, float z) const noexcept {
  std::uint64_t key;
  const float fx = std::floor(x * inv_voxel_size_), fy = std::floor(y * inv_voxel_size_),
              fz = std::floor(z * inv_voxel_size_);
  if (!(std::fabs(fx) < 2e6f && std::fabs(fy) < 2e6f && std::fabs(fz) < 2e6f) ||
      !pack_key(static_cast<std::int64_t>(fx), static_cast<std::int64_t>(fy),
                static_cast<std::int64_t>(fz), &key))
    return nullptr;
  std::size_t i = mix(key) & mask_;
  for (;;) {
    const Voxel& v = table_[i];
    if (v.key == key) return &v;
    if (v.key == kEmptyKey) return nullptr;
    i = (i + 1) & mask_;
  }
}

std::size_t VoxelHash::copy_to(Voxel* dst) const noexcept {
  for (std::size_t i = 0; i < size_; ++i) dst[i] = table_[order_[i]];
  return size_;
}

}  // namespace echosight
