#pragma once
// VoxelHashStage: the voxel map's one writer. Inserts every point batch, serves snapshot
// requests between batches, and records the end-to-end latency: from the moment a frame and
// its bracketing poses were both available (t_ready) to its points being in the hash.
// Thread: "voxel_hash". Input: points ring. Voxels refused because the table is full or out
// of the key range are counted per point (refused_full, out_of_range), never silently lost.
// Taps (the DDS publisher): after each insert the batch is copied into every tap ring with
// try_push; a full tap skips that batch for that reader and counts it (tap_full), so a slow
// consumer never holds the hash back. A lossless tap (the health monitor's in an unpaced
// replay, where nothing is live) holds the next batch back until it has room instead: the stage
// then idles until the tap's reader rings it. finish() closes the taps.
// Evidence (with a carver attached): after the batch is in the map, stamped and copied to the
// taps, its beams carve the free water they crossed (RayCarver). The end-to-end latency ends
// before the carving: the frame's points are in the map by then; carving that ran longer than a
// frame period would show as the next frame's wait.
#include <atomic>
#include <stdexcept>

#include "pipeline/messages/point_batch_msg.h"
#include "pipeline/runtime/latency_histogram.h"
#include "pipeline/runtime/spsc_ring.h"
#include "pipeline/runtime/stage.h"
#include "pipeline/voxel/ray_carver.h"
#include "pipeline/voxel/voxel_hash.h"
#include "pipeline/voxel/voxel_snapshot.h"

namespace echosight {

class VoxelHashStage final : public Stage {
 public:
  // The DDS publisher, the worker, the checkpoint writer, the recorder, the OpenIGTLink server.
  static constexpr int kMaxExchanges = 6;

  VoxelHashStage(VoxelHash* hash, SpscRing<PointBatchMsg>* in);
  // Before start: a snapshot exchange whose reader may request copies while running.
  // Before start. Throws std::logic_error past kMaxExchanges (a wiring error, not input).
  void add_exchange(VoxelSnapshotExchange* x) {
    if (n_exchanges_ >= kMaxExchanges)
      throw std::logic_error("voxel_hash: too many snapshot exchanges");
    exchanges_[n_exchanges_++] = x;
  }
  // Before start: a ring that receives a copy of every inserted batch; lossless: the stage
  // waits for room in it (attach this stage's doorbell as the ring's producer bell).
  void add_tap(SpscRing<PointBatchMsg>* tap, bool lossless = false) {
    if (n_taps_ >= kMaxExchanges) throw std::logic_error("voxel_hash: too many points taps");
    tap_lossless_[n_taps_] = lossless;
    taps_[n_taps_++] = tap;
  }
  // Before start: frame numbers in the map are frame_seq + offset (a resumed map's frames come
  // first; the evidence counts once per frame number).
  void set_frame_offset(std::uint32_t offset) { frame_offset_ = offset; }
  // Before start: carve each batch's rays into the map.
  void set_carver(RayCarver* carver) { carver_ = carver; }
  // Carving totals so far (any thread; relaxed).
  CarveCounts carve_counts() const noexcept;
  LatencyHistogram carve_time;  // per batch with rays
  Step step() noexcept override;
  void finish() noexcept override;
  std::uint64_t tap_full() const noexcept { return tap_full_.load(std::memory_order_relaxed); }
  // The batches one tap missed (any thread; nullptr for a ring that is not a tap).
  const std::atomic<std::uint64_t>* tap_misses(const SpscRing<PointBatchMsg>* tap) const noexcept {
    for (int i = 0; i < n_taps_; ++i)
      if (taps_[i] == tap) return &tap_misses_[i];
    return nullptr;
  }
  TimeNs idle_wait_ns() const noexcept override { return 5'000'000; }

  LatencyHistogram end_to_end;  // t_ready -> in the hash
  std::uint64_t points_inserted() const noexcept { return points_.load(std::memory_order_relaxed); }
  std::uint64_t batches() const noexcept { return batches_.load(std::memory_order_relaxed); }

 private:
  void serve() noexcept;
  void copy_to_tap(const PointBatchMsg& p, TimeNs t_hashed, int tap) noexcept;
  VoxelHash* hash_;
  SpscRing<PointBatchMsg>* in_;
  VoxelSnapshotExchange* exchanges_[kMaxExchanges] = {};
  int n_exchanges_ = 0;
  SpscRing<PointBatchMsg>* taps_[kMaxExchanges] = {};
  bool tap_lossless_[kMaxExchanges] = {};
  int n_taps_ = 0;
  std::atomic<std::uint64_t> tap_full_{0};
  std::atomic<std::uint64_t> tap_misses_[kMaxExchanges] = {};
  int refused_full_ = 0, out_of_range_ = 0;
  std::atomic<std::uint64_t> points_{0};
  std::atomic<std::uint64_t> batches_{0};
  RayCarver* carver_ = nullptr;
  std::uint32_t frame_offset_ = 0;
  std::atomic<std::uint64_t> rays_{0}, rays_non_finite_{0}, rays_clipped_{0}, visited_{0},
      updates_{0}, grazed_{0};
};

}  // namespace echosight
