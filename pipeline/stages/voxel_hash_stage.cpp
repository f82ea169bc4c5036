#include "stages/voxel_hash_stage.h"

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

Stage::Step VoxelHashStage::step() noexcept {
  serve();
  PointBatchMsg* p = in_->front();
  if (p == nullptr) return in_->drained() ? Step::kFinished : Step::kIdle;
  const TimeNs t0 = monotonic_ns();
  counters_.count_in();
  const std::uint32_t frame = static_cast<std::uint32_t>(p->frame_seq);
  std::uint64_t full = 0, range = 0;
  for (std::uint32_t i = 0; i < p->count; ++i) {
    const PointXYZI& q = p->points[i];
    switch (hash_->insert(q.x, q.y, q.z, q.intensity, frame)) {
      case VoxelHash::Insert::kRefusedFull: ++full; break;
      case VoxelHash::Insert::kOutOfRange: ++range; break;
      default: break;
    }
  }
  if (full) counters_.count_drop(refused_full_, full);
  if (range) counters_.count_drop(out_of_range_, range);
  points_.store(points_.load(std::memory_order_relaxed) + p->count - full - range,
                std::memory_order_relaxed);
  const TimeNs t_ready = p->t_ready_ns;
  in_->pop();
  const TimeNs t1 = monotonic_ns();
  end_to_end.record(t1 - t_ready);
  counters_.service.record(t1 - t0);
  counters_.count_out();
  batches_.store(batches_.load(std::memory_order_relaxed) + 1, std::memory_order_relaxed);
  return Step::kWorked;
}

}  // namespace echosight
