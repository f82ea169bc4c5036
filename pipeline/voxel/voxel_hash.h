#pragma once
// VoxelHash: the growing point cloud, binned into cubic voxels (default 1 mm).
//
// Fixed-capacity open addressing (linear probing, power-of-two table) allocated once at
// construction. A voxel's home slot is its 4x4x4 block's region (murmur3 finaliser of the
// block key, 64 slots) plus its place in the block, so the points of a sweep, which follow
// surfaces, keep hitting the same cache lines. Each voxel keeps the running mean
// position of its points, hit count, max and mean intensity, first and last frame.
// When the table holds max_load_factor * capacity voxels, new voxels are refused and counted
// (existing voxels still update): the table never grows, so insert() never allocates.
// Keys pack 21 signed bits per axis: coordinates beyond +-2^20 voxels (+-1048 m at 1 mm) are
// refused as out of range.
// Evidence (occupancy_params.h): each voxel keeps a clamped log-odds of being occupied; a frame
// with points in it adds `hit` once, a frame whose beams pass through it (RayCarver) adds
// `miss` once. Only voxels at or above the threshold are output (copy_to, is_output); the
// others stay in the map. The map counts voxels confirmed (crossed the threshold upwards) and
// faded (crossed it downwards).
//
// Contract: one writer thread (the voxel hash stage) calls insert(); no reader touches the
// live table while the pipeline runs: readers get a copy through VoxelSnapshotExchange, or
// read directly after the writer has been joined.
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <memory>

#include "pipeline/messages/point_batch_msg.h"
#include "pipeline/voxel/occupancy_params.h"

namespace echosight {

struct Voxel {
  std::uint64_t key = 0;      // packed (ix, iy, iz); kEmptyKey when the slot is free
  float mean[3] = {0, 0, 0};  // mean position of the points binned here, metres, base frame
  float intensity_max = 0;
  float intensity_sum = 0;
  std::uint32_t count = 0;  // points binned here
  std::uint32_t first_frame = 0;
  std::uint32_t last_frame = 0;
  float log_odds = 0;                   // occupancy evidence, clamped (OccupancyParams)
  std::uint32_t last_miss_frame = ~0u;  // the last frame a beam carved it (one miss per frame)
  float intensity_mean() const { return count ? intensity_sum / static_cast<float>(count) : 0.f; }
  // Occupancy probability of the log-odds: the confidence field of the outputs.
  float confidence() const;
};
static_assert(sizeof(Voxel) == 48, "voxel layout: keep it dense, it is copied for snapshots");

class VoxelHash {
 public:
  static constexpr std::uint64_t kEmptyKey = ~std::uint64_t{0};
  enum class Insert { kNew, kUpdated, kRefusedFull, kOutOfRange };

  // capacity is rounded up to a power of two; max_load_factor in (0, 0.95].
  VoxelHash(std::size_t capacity, double voxel_size_m, double max_load_factor,
            const OccupancyParams& occupancy = {});

  Insert insert(float x, float y, float z, float intensity, std::uint32_t frame) noexcept;
  struct BatchCounts {
    std::uint32_t added = 0, updated = 0, refused_full = 0, out_of_range = 0;
  };
  // The same as insert() for each point, in order (identical result), faster: the slots of a
  // chunk of points are prefetched before they are touched.
  // Each point's confidence is set to its voxel's after the insert (0 where refused).
  BatchCounts insert_batch(PointXYZI* points, std::uint32_t n, std::uint32_t frame) noexcept;

  // --- evidence ---
  const OccupancyParams& occupancy() const noexcept { return occ_; }
  bool is_output(const Voxel& v) const noexcept {
    return !occ_.enabled || v.log_odds >= occ_.threshold;
  }
  // A beam of `frame` passed through v: one miss per frame, never on a voxel hit in `frame`
  // (its own echoes win, as in OctoMap). Returns true when v's evidence changed.
  bool apply_miss(Voxel* v, std::uint32_t frame) noexcept;
  // The live voxel with this key, or nullptr (the carver's lookup; the writer thread only).
  Voxel* lookup(std::uint64_t key) noexcept;
  // False when no voxel of the 4x4x4 block holding voxel (ix, iy, iz) has ever been stored
  // (a bit per hashed block, set on creation; true may be a collision): a beam through empty
  // water skips the hash probe, which is most of what carving costs.
  bool block_may_hold(std::int64_t ix, std::int64_t iy, std::int64_t iz) const noexcept {
    const std::uint64_t b =
        block_bit(static_cast<std::uint64_t>(ix >> 2), static_cast<std::uint64_t>(iy >> 2),
                  static_cast<std::uint64_t>(iz >> 2));
    return (block_bits_[b >> 6] >> (b & 63)) & 1u;
  }
  std::size_t output_size() const noexcept { return occ_.enabled ? output_ : size_; }
  std::uint64_t confirmed() const noexcept { return confirmed_; }
  std::uint64_t faded() const noexcept { return faded_; }

  std::size_t size() const noexcept { return size_; }
  std::size_t capacity() const noexcept { return capacity_; }
  std::size_t max_voxels() const noexcept { return max_voxels_; }
  double voxel_size() const noexcept { return voxel_size_; }
  // The capture stamp of the newest frame whose points are in the map (0 before the first),
  // set by the writer after each batch: what a result computed from the map (or a snapshot of
  // it) is stamped with, so a subscriber's receipt time minus it is capture -> result.
  void note_capture(TimeNs t_capture_ns) noexcept {
    if (t_capture_ns > newest_capture_ns_) newest_capture_ns_ = t_capture_ns;
  }
  TimeNs newest_capture_ns() const noexcept { return newest_capture_ns_; }
  std::uint64_t refused_full() const noexcept { return refused_full_; }
  std::uint64_t out_of_range() const noexcept { return out_of_range_; }
  std::uint64_t probes() const noexcept { return probes_; }

  // Stored voxels (output or not) in insertion order (dense list of slot indices).
  const Voxel& stored(std::size_t i) const noexcept { return slots_[order_[i]]; }
  // Copies the output voxels (is_output) into dst (room for size() voxels), in insertion
  // order; returns the count.
  std::size_t copy_to(Voxel* dst) const noexcept;
  // Copies every stored voxel (a checkpoint of the whole map), in insertion order.
  std::size_t copy_all_to(Voxel* dst) const noexcept;
  // Puts a voxel of a checkpoint back as it was (key, means, counts, frames, evidence), before
  // the map is used (--resume). False when its key is taken already or the map is full.
  bool restore(const Voxel& v) noexcept;

  static bool pack_key(std::int64_t ix, std::int64_t iy, std::int64_t iz,
                       std::uint64_t* key) noexcept;
  static void unpack_key(std::uint64_t key, std::int64_t* ix, std::int64_t* iy,
                         std::int64_t* iz) noexcept;
  const Voxel* find(float x, float y, float z) const noexcept;

 private:
  Insert insert_at(std::uint64_t key, std::size_t home, float x, float y, float z, float intensity,
                   std::uint32_t frame, float* log_odds) noexcept;
  void add_evidence(Voxel* v, float delta) noexcept;
  std::uint64_t block_bit(std::uint64_t bx, std::uint64_t by, std::uint64_t bz) const noexcept {
    std::uint64_t k =
        bx * 0x9E3779B97F4A7C15ULL ^ by * 0xC2B2AE3D27D4EB4FULL ^ bz * 0x165667B19E3779F9ULL;
    k ^= k >> 29;
    return k & block_mask_;
  }
  void mark_block(std::uint64_t key) noexcept;
  std::unique_ptr<std::uint64_t[]> block_bits_;
  std::uint64_t block_mask_ = 0;
  OccupancyParams occ_;
  std::size_t output_ = 0;
  std::uint64_t confirmed_ = 0, faded_ = 0;
  std::size_t capacity_;
  std::size_t mask_;
  std::size_t max_voxels_;
  double voxel_size_;
  float inv_voxel_size_;
  struct FreeDeleter {
    void operator()(Voxel* p) const noexcept { std::free(p); }
  };
  std::unique_ptr<Voxel, FreeDeleter> table_;  // aligned_alloc'ed (huge pages), see constructor
  Voxel* slots_ = nullptr;                     // table_.get()
  std::unique_ptr<std::uint32_t[]> order_;
  std::size_t size_ = 0;
  TimeNs newest_capture_ns_ = 0;
  std::uint64_t refused_full_ = 0;
  std::uint64_t out_of_range_ = 0;
  std::uint64_t probes_ = 0;
};

}  // namespace echosight
