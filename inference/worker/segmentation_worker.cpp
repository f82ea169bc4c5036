#include "inference/worker/segmentation_worker.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "inference/seg_classes.h"

namespace echosight::seg {

namespace {
// The family of a part label: 1 airplane (body, wing, tail, engine), 2 ship, 0 none.
int family(int label) noexcept { return label == 0 ? 0 : label <= 4 ? 1 : 2; }
}  // namespace

SegmentationWorker::SegmentationWorker(const SegmentationWorkerParams& params,
                                       std::unique_ptr<PointNetKernel> kernel,
                                       VoxelSnapshotExchange* exchange, const Stage* upstream,
                                       const VoxelHash* final_map, SegmentationSink* sink,
                                       std::unique_ptr<completion::ObjectCompleter> completer)
    : Stage("segmentation"),
      params_(params),
      segmenter_(std::move(kernel), static_cast<std::size_t>(params.max_region_points)),
      exchange_(exchange),
      upstream_(upstream),
      final_map_(final_map),
      sink_(sink),
      period_ns_(ns_from_seconds(params.cycle_period_s)),
      budget_ns_(ns_from_seconds(params.budget_s)),
      region_xyz_(3 * static_cast<std::size_t>(params.max_region_points)),
      region_keys_(static_cast<std::size_t>(params.max_region_points)),
      labels_(static_cast<std::size_t>(params.max_region_points)),
      completer_(std::move(completer)) {
  clusters_ = std::make_unique<ClusterFilter>(
      std::max(exchange ? exchange->capacity() : 0, final_map ? final_map->max_voxels() : 0),
      params.clusters);
  budget_miss_ = counters_.add_reason("budget_miss");
  too_small_ = counters_.add_reason("region_too_small");
  for (int a = 0; a < 3; ++a) use_roi_ = use_roi_ || params.roi_max_m[a] > params.roi_min_m[a];
  if (use_roi_)
    for (int a = 0; a < 3; ++a)
      if (!(params.roi_max_m[a] > params.roi_min_m[a])) use_roi_ = false;
  if (completer_) {
    object_xyz_.resize(3 * static_cast<std::size_t>(params.max_region_points));
    object_labels_.resize(static_cast<std::size_t>(params.max_region_points));
    // Warm-up: pages every buffer in and gives the first expected completion time.
    const std::size_t n =
        std::clamp<std::size_t>(static_cast<std::size_t>(params.completion.min_points), 1,
                                static_cast<std::size_t>(params.max_region_points));
    for (std::size_t i = 0; i < 3 * n; ++i)
      object_xyz_[i] = 0.01f * static_cast<float>((i * 7919) % 101);
    const TimeNs t0 = monotonic_ns();
    (void)completer_->complete(object_xyz_.data(), n);
    completion_ns_.store(monotonic_ns() - t0, std::memory_order_relaxed);
  }
}

bool SegmentationWorker::in_roi(const float* p) const noexcept {
  for (int a = 0; a < 3; ++a)
    if (p[a] < params_.roi_min_m[a] || p[a] > params_.roi_max_m[a]) return false;
  return true;
}

std::size_t SegmentationWorker::crop(const Voxel* voxels, const VoxelHash* map,
                                     std::size_t n) noexcept {
  // What the glasses see: the output voxels in the clusters the cues keep (snapshots
  // hold output voxels only; the final map is filtered by is_output in apply_map).
  const std::size_t kept = voxels ? clusters_->apply(voxels, n) : clusters_->apply_map(*map);
  const auto voxel = [&](std::size_t k) -> const Voxel& {
    const std::size_t i = clusters_->kept()[k];
    return voxels ? voxels[i] : map->stored(i);
  };
  std::size_t in_region = kept;
  if (use_roi_) {
    in_region = 0;
    for (std::size_t k = 0; k < kept; ++k) in_region += in_roi(voxel(k).mean);
  }
  // Too many: an even stride over the region (the voxels are in insertion order, i.e. scan
  // order, so cutting the tail would drop the last-scanned ground, the object perhaps).
  const auto max = static_cast<std::size_t>(params_.max_region_points);
  const std::size_t stride = in_region > max ? (in_region + max - 1) / max : 1;
  std::size_t m = 0, seen = 0;
  for (std::size_t k = 0; k < kept && m < max; ++k) {
    const Voxel& v = voxel(k);
    if (use_roi_ && !in_roi(v.mean)) continue;
    if (seen++ % stride != 0) continue;
    std::copy(v.mean, v.mean + 3, &region_xyz_[3 * m]);
    region_keys_[m] = v.key;
    ++m;
  }
  if (stride > 1)
    truncated_.store(truncated_.load(std::memory_order_relaxed) + 1, std::memory_order_relaxed);
  return m;
}

void SegmentationWorker::cut_out(std::size_t n) noexcept {
  int votes[kSegClassCount] = {};
  float lo[3], hi[3];
  double sum[3] = {0, 0, 0};
  std::fill(lo, lo + 3, std::numeric_limits<float>::max());
  std::fill(hi, hi + 3, std::numeric_limits<float>::lowest());
  std::size_t k = 0;
  for (std::size_t i = 0; i < n; ++i) {
    if (labels_[i] == 0 || labels_[i] >= kSegClassCount) continue;
    ++votes[labels_[i]];
    for (int a = 0; a < 3; ++a) {
      const float v = region_xyz_[3 * i + static_cast<std::size_t>(a)];
      lo[a] = std::min(lo[a], v), hi[a] = std::max(hi[a], v), sum[a] += v;
      if (completer_) object_xyz_[3 * k + static_cast<std::size_t>(a)] = v;
    }
    if (completer_) object_labels_[k] = labels_[i];
    ++k;
  }
  object_ = SegmentedObject{};
  object_.points = k;
  if (k == 0) return;
  int best = 1;
  for (int c = 2; c < kSegClassCount; ++c)
    if (votes[c] > votes[best]) best = c;
  int same_family = 0;
  for (int c = 1; c < kSegClassCount; ++c)
    if (family(c) == family(best)) same_family += votes[c];
  object_.id = 1;  // one object of interest per region
  object_.label = static_cast<std::uint32_t>(best);
  object_.score = static_cast<float>(same_family) / static_cast<float>(k);
  for (int a = 0; a < 3; ++a) {
    object_.centroid[a] = static_cast<float>(sum[a] / static_cast<double>(k));
    object_.extent[a] = hi[a] - lo[a];
  }
}

void SegmentationWorker::count_miss(TimeNs elapsed) noexcept {
  counters_.count_drop(budget_miss_);
  counters_.service.record(elapsed);
  budget_used_.store(static_cast<double>(elapsed) /
                         static_cast<double>(budget_ns_.load(std::memory_order_relaxed)),
                     std::memory_order_relaxed);
}

void SegmentationWorker::report() noexcept {
  if (!sink_) return;
  WorkerCycleMsg m;
  m.cycles = counters_.in();
  m.published = counters_.out();
  m.budget_misses = counters_.drops(budget_miss_);
  m.budget_s = budget_s();
  m.budget_used = budget_used_.load(std::memory_order_relaxed);
  sink_->report_cycle(m);
}

void SegmentationWorker::run_commands() noexcept {
  if (!commands_) return;
  while (const WorkerCommand* c = commands_->front()) {
    if (c->kind == WorkerCommand::Kind::kSetBudget && c->value > 0)
      budget_ns_.store(ns_from_seconds(c->value), std::memory_order_relaxed);
    commands_->pop();
  }
}

bool SegmentationWorker::run_cycle(const Voxel* voxels, const VoxelHash* map, std::size_t n,
                                   const Stamps& at) noexcept {
  const bool published = run_cycle_inner(voxels, map, n, at);
  report();
  return published;
}

bool SegmentationWorker::run_cycle_inner(const Voxel* voxels, const VoxelHash* map, std::size_t n,
                                         const Stamps& at) noexcept {
  const TimeNs t0 = monotonic_ns();
  counters_.count_in();
  const std::size_t m = crop(voxels, map, n);
  if (m < static_cast<std::size_t>(params_.min_region_points)) {
    counters_.count_drop(too_small_);
    return false;
  }
  if (monotonic_ns() - t0 > budget_ns_.load(std::memory_order_relaxed))
    return count_miss(monotonic_ns() - t0), false;
  if (!segmenter_.segment(region_xyz_.data(), m, labels_.data())) {
    counters_.count_drop(too_small_);  // cannot happen: 0 < m <= max_region_points
    return false;
  }
  cut_out(m);
  const TimeNs elapsed = monotonic_ns() - t0;
  if (elapsed > budget_ns_.load(std::memory_order_relaxed)) return count_miss(elapsed), false;
  counters_.service.record(elapsed);
  budget_used_.store(static_cast<double>(elapsed) /
                         static_cast<double>(budget_ns_.load(std::memory_order_relaxed)),
                     std::memory_order_relaxed);
  object_points_.store(object_.points, std::memory_order_relaxed);
  ++published_cycles_;
  if (sink_) {
    SegmentationMsg msg;
    msg.cycle = published_cycles_;
    msg.snapshot_epoch = at.epoch;
    msg.t_snapshot_ns = at.snapshot_ns;
    msg.t_capture_ns = at.capture_ns;
    msg.count = m;
    msg.xyz = region_xyz_.data();
    msg.labels = labels_.data();
    msg.keys = region_keys_.data();
    msg.objects = &object_;
    msg.object_count = object_.points ? 1 : 0;
    sink_->publish_segmentation(msg);
  }
  counters_.count_out();
  if (completer_ && object_.points >= static_cast<std::size_t>(params_.completion.min_points))
    complete(published_cycles_, at, map != nullptr);
  return true;
}

void SegmentationWorker::complete(std::uint64_t cycle, const Stamps& at, bool last) noexcept {
  const TimeNs budget = ns_from_seconds(params_.completion.budget_s);
  const TimeNs expected = completion_ns_.load(std::memory_order_relaxed);
  const TimeNs t0 = monotonic_ns();
  // The last cycle has no next one to make room for.
  if (expected > budget || (!last && t0 + expected > next_cycle_ns_)) {
    bump(completion_skipped_);
    return;
  }
  const std::size_t n =
      completer_->complete(object_xyz_.data(), object_.points, nullptr, object_labels_.data());
  const TimeNs elapsed = monotonic_ns() - t0;
  completion_ns_.store(elapsed, std::memory_order_relaxed);
  if (elapsed > budget) {
    bump(completion_misses_);
    return;
  }
  bump(completions_);
  completed_points_.store(n, std::memory_order_relaxed);
  if (!sink_) return;
  CompletedObjectMsg msg;
  msg.cycle = cycle;
  msg.snapshot_epoch = at.epoch;
  msg.t_snapshot_ns = at.snapshot_ns;
  msg.t_capture_ns = at.capture_ns;
  msg.id = object_.id;
  msg.label = object_.label;
  msg.input_points = object_.points;
  msg.count = n;
  msg.xyz = completer_->points()->data();
  msg.labels = completer_->labels();
  msg.measured = completer_->measured();
  sink_->publish_completion(msg);
}

Stage::Step SegmentationWorker::step() noexcept {
  run_commands();
  if (upstream_->finished.load(std::memory_order_acquire)) return Step::kFinished;
  const TimeNs now = monotonic_ns();
  if (!requested_) {
    if (now < next_cycle_ns_) return Step::kIdle;
    exchange_->request();
    requested_ = true;
    // Periods missed while the last cycle ran are not made up.
    const TimeNs due = next_cycle_ns_ ? next_cycle_ns_ : now;
    next_cycle_ns_ = std::max(due + period_ns_, now);
    return Step::kWorked;
  }
  if (exchange_->pending()) return Step::kIdle;
  requested_ = false;
  const VoxelSnapshot* s = exchange_->latest();
  if (!s || s->epoch == last_epoch_) return Step::kIdle;
  last_epoch_ = s->epoch;
  run_cycle(s->voxels.get(), nullptr, s->count, {s->epoch, s->t_copied_ns, s->t_newest_capture_ns});
  return Step::kWorked;
}

void SegmentationWorker::finish() noexcept {
  if (final_map_ && upstream_->finished.load(std::memory_order_acquire))
    run_cycle(nullptr, final_map_, final_map_->size(),
              {last_epoch_ + 1, monotonic_ns(), final_map_->newest_capture_ns()});
  if (sink_) sink_->close();
}

}  // namespace echosight::seg
