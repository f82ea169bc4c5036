#include "pipeline/stages/voxel_hash_stage.h"

#include <algorithm>

namespace echosight {

VoxelHashStage::VoxelHashStage(VoxelHash* hash, SpscRing<PointBatchMsg>* in)
    : Stage("voxel_hash"), hash_(hash), in_(in) {
  refused_full_ = counters_.add_reason("points_refused_full");
  out_of_range_ = counters_.add_reason("points_out_of_range");
}

void VoxelHashStage::serve() noexcept {
  for (int i = 0; i < n_exchanges_; ++i)
    exchanges_[i]->serve(*hash_, batches_.load(std::memory_order_relaxed));
}

namespace {

// Copies the header and the used points only (a batch slot holds kMaxBeams points).
bool copy_batch(const PointBatchMsg& p, TimeNs t_hashed, SpscRing<PointBatchMsg>* tap) noexcept {
  PointBatchMsg* d = tap->claim();
  if (d == nullptr) return false;
  d->header = p.header;
  d->header.trace.hashed_ns = t_hashed;
  std::copy(p.points, p.points + p.header.count, d->points);
  tap->publish();
  return true;
}

}  // namespace

void VoxelHashStage::copy_to_tap(const PointBatchMsg& p, TimeNs t_hashed, int tap) noexcept {
  if (!copy_batch(p, t_hashed, taps_[tap])) {
    tap_full_.store(tap_full_.load(std::memory_order_relaxed) + 1, std::memory_order_relaxed);
    tap_misses_[tap].store(tap_misses_[tap].load(std::memory_order_relaxed) + 1,
                           std::memory_order_relaxed);
  }
}

CarveCounts VoxelHashStage::carve_counts() const noexcept {
  CarveCounts c;
  c.rays = rays_.load(std::memory_order_relaxed);
  c.rays_non_finite = rays_non_finite_.load(std::memory_order_relaxed);
  c.rays_clipped = rays_clipped_.load(std::memory_order_relaxed);
  c.voxels_visited = visited_.load(std::memory_order_relaxed);
  c.voxel_updates = updates_.load(std::memory_order_relaxed);
  c.voxels_grazed = grazed_.load(std::memory_order_relaxed);
  return c;
}

void VoxelHashStage::finish() noexcept {
  for (int i = 0; i < n_taps_; ++i) taps_[i]->close();
}

Stage::Step VoxelHashStage::step() noexcept {
  serve();
  PointBatchMsg* p = in_->front();
  if (p == nullptr) return in_->drained() ? Step::kFinished : Step::kIdle;
  for (int i = 0; i < n_taps_; ++i)
    if (tap_lossless_[i] && taps_[i]->size() >= taps_[i]->capacity()) return Step::kIdle;
  const TimeNs t0 = monotonic_ns();
  counters_.count_in();
  const std::uint32_t frame = static_cast<std::uint32_t>(p->header.frame_seq) + frame_offset_;
  const VoxelHash::BatchCounts c = hash_->insert_batch(p->points, p->header.count, frame);
  if (c.refused_full) counters_.count_drop(refused_full_, c.refused_full);
  if (c.out_of_range) counters_.count_drop(out_of_range_, c.out_of_range);
  points_.store(points_.load(std::memory_order_relaxed) + c.added + c.updated,
                std::memory_order_relaxed);
  const TimeNs t_ready = p->header.t_ready_ns;
  const TimeNs t_hashed = monotonic_ns();
  for (int i = 0; i < n_taps_; ++i) copy_to_tap(*p, t_hashed, i);
  const TimeNs t1 = monotonic_ns();
  end_to_end.record(t1 - t_ready);
  if (carver_ != nullptr && p->ray_count > 0) {
    const CarveCounts k = carver_->carve(hash_, p->rays, p->ray_count, frame);
    const auto bump = [](std::atomic<std::uint64_t>& a, std::uint64_t v) {
      a.store(a.load(std::memory_order_relaxed) + v, std::memory_order_relaxed);
    };
    bump(rays_, k.rays);
    bump(rays_non_finite_, k.rays_non_finite);
    bump(rays_clipped_, k.rays_clipped);
    bump(visited_, k.voxels_visited);
    bump(updates_, k.voxel_updates);
    bump(grazed_, k.voxels_grazed);
    carve_time.record(monotonic_ns() - t1);
  }
  hash_->note_capture(p->header.t_capture_ns);
  in_->pop();
  counters_.service.record(monotonic_ns() - t0);
  counters_.count_out();
  batches_.store(batches_.load(std::memory_order_relaxed) + 1, std::memory_order_relaxed);
  return Step::kWorked;
}

}  // namespace echosight
