#include "pipeline/output/checkpoint_writer.h"

#include <algorithm>
#include <cstdio>

namespace echosight {

namespace {
constexpr std::size_t kStagingBytes = 1 << 20;
constexpr const char* kCloudComment =
    "echosight evidence map checkpoint: metres, base frame; intensity = mean grey level; count "
    "= points per voxel; confidence = occupancy probability; label 0 (the final cloud.ply has "
    "the segmentation's)";
}  // namespace

CheckpointWriter::CheckpointWriter(const std::string& dir, double period_s,
                                   VoxelSnapshotExchange* exchange, const VoxelHash* map,
                                   const Stage* upstream, const ClusterCue& cue)
    : Stage("checkpoint"),
      exchange_(exchange),
      map_(map),
      upstream_(upstream),
      period_ns_(ns_from_seconds(period_s)),
      clusters_(exchange->capacity(), cue),
      staging_(new char[kStagingBytes]),
      staging_size_(kStagingBytes),
      ply_(dir + "/cloud.ply"),
      pcd_(dir + "/cloud.pcd"),
      map_ply_(dir + "/map.ply") {
  failed_reason_ = counters_.add_reason("write_failed");
}

template <class Record, class Fill>
bool CheckpointWriter::write_file(AtomicFile& f, const char* header, std::size_t header_size,
                                  std::size_t n, Fill&& fill) noexcept {
  if (header_size == 0 || !f.begin() || !f.write(header, header_size)) return false;
  const std::size_t per = staging_size_ / sizeof(Record);
  auto* r = reinterpret_cast<Record*>(staging_.get());
  for (std::size_t i = 0; i < n; i += per) {
    const std::size_t m = std::min(per, n - i);
    for (std::size_t k = 0; k < m; ++k) r[k] = fill(i + k);
    if (!f.write(r, m * sizeof(Record))) return false;
  }
  return f.commit();
}

bool CheckpointWriter::write(const VoxelSnapshot& s) noexcept {
  const Voxel* v = s.voxels.get();
  const std::size_t kept = clusters_.apply_output(v, s.count, *map_);
  const std::uint32_t* idx = clusters_.kept();
  char header[1024];
  const auto cloud = [&](std::size_t i) { return cloud_record(v[idx[i]], 0); };
  // map.ply first: a crash between the files leaves a map at least as new as the cloud.
  bool ok = write_file<MapRecord>(
      map_ply_, header, format_map_ply_header(header, sizeof header, s.count, map_->voxel_size()),
      s.count, [&](std::size_t i) { return map_record(v[i]); });
  const AtomicFile* bad = ok ? nullptr : &map_ply_;
  if (ok) {
    ok = write_file<CloudRecord>(
        ply_, header, format_cloud_ply_header(header, sizeof header, kept, kCloudComment), kept,
        cloud);
    if (!ok) bad = &ply_;
  }
  if (ok) {
    ok = write_file<CloudRecord>(pcd_, header, format_cloud_pcd_header(header, sizeof header, kept),
                                 kept, cloud);
    if (!ok) bad = &pcd_;
  }
  if (!ok && failed() == 0) {
    const char* e = bad->error();
    if (!*e) e = "header too long";
    std::snprintf(error_, sizeof error_, "%s", e);
  }
  if (ok) last_voxels_.store(kept, std::memory_order_relaxed);
  return ok;
}

Stage::Step CheckpointWriter::step() noexcept {
  if (upstream_->finished.load(std::memory_order_acquire)) return Step::kFinished;
  const TimeNs now = monotonic_ns();
  if (!requested_) {
    if (next_ns_ == 0) next_ns_ = now + period_ns_;  // the first after one period
    if (now < next_ns_) return Step::kIdle;
    exchange_->request();
    requested_ = true;
    return Step::kWorked;
  }
  if (exchange_->pending()) return Step::kIdle;
  requested_ = false;
  const VoxelSnapshot* s = exchange_->latest();
  if (s) {
    counters_.count_in();
    const TimeNs t0 = monotonic_ns();
    const bool ok = write(*s);
    const TimeNs dt = monotonic_ns() - t0;
    counters_.service.record(dt);
    last_write_ns_.store(dt, std::memory_order_relaxed);
    if (ok) {
      written_.store(written() + 1, std::memory_order_relaxed);
      counters_.count_out();
    } else {
      // error_ is written before the count that makes error() read it.
      failed_.store(failed() + 1, std::memory_order_release);
      counters_.count_drop(failed_reason_);
    }
  }
  // Periods are counted from the end of a checkpoint: a slow disk spaces them out.
  next_ns_ = monotonic_ns() + period_ns_;
  return Step::kWorked;
}

}  // namespace echosight
