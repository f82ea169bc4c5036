#pragma once
// CheckpointWriter: a crash, an OOM kill or a power cut must not lose the survey. Every
// period (`[output] checkpoint_s`) it asks the voxel hash stage for a copy of the whole map and
// writes it to --out atomically (atomic_file.h): cloud.ply and cloud.pcd as a finished run
// writes them (the output voxels in the clusters the cluster cues keep; labels 0: the
// segmentation's come with the run's final files), and map.ply, every stored voxel with its
// evidence (map_checkpoint.h), from which `echosightd --resume DIR` goes on. After a crash the
// folder holds the last complete checkpoint.
// Thread: "checkpoint" ([threads.checkpoint]), off the acquisition core, SCHED_OTHER.
//
// Contract
// - Constructed on the main thread with every buffer: the exchange (one buffer of max_voxels),
//   a staging buffer for the records, the cluster filter and the file paths; step() allocates
//   nothing, takes no locks and never throws: file errors are counted and the first is kept
//   (error()), and the next checkpoint tries again.
// - Acquisition never waits: the only link to the pipeline is the snapshot exchange.
// - Not watched by the stall detector (watched() false): a slow disk makes a checkpoint late,
//   it must not make systemd restart the scan.
// - Finishes with the voxel hash stage: the run's final outputs replace the checkpoint.
#include <atomic>
#include <memory>
#include <string>

#include "pipeline/output/atomic_file.h"
#include "pipeline/output/cloud_writers.h"
#include "pipeline/output/map_checkpoint.h"
#include "pipeline/runtime/stage.h"
#include "pipeline/voxel/cluster_filter.h"
#include "pipeline/voxel/voxel_snapshot.h"

namespace echosight {

class CheckpointWriter final : public Stage {
 public:
  // map: the live map, read only for its voxel size and output test (is_output: settings
  // fixed at construction); upstream: the voxel hash stage (finished flag).
  CheckpointWriter(const std::string& dir, double period_s, VoxelSnapshotExchange* exchange,
                   const VoxelHash* map, const Stage* upstream, const ClusterCue& cue);

  Step step() noexcept override;
  TimeNs idle_wait_ns() const noexcept override { return 50'000'000; }
  bool watched() const noexcept override { return false; }

  // Any thread.
  std::uint64_t written() const noexcept { return written_.load(std::memory_order_relaxed); }
  std::uint64_t failed() const noexcept { return failed_.load(std::memory_order_relaxed); }
  std::uint64_t last_voxels() const noexcept {
    return last_voxels_.load(std::memory_order_relaxed);
  }
  double last_write_s() const noexcept {
    return seconds_from_ns(last_write_ns_.load(std::memory_order_relaxed));
  }
  // The first failure, "" when none (any thread once failed() > 0).
  const char* error() const noexcept {
    return failed_.load(std::memory_order_acquire) ? error_ : "";
  }

 private:
  bool write(const VoxelSnapshot& s) noexcept;
  template <class Record, class Fill>
  bool write_file(AtomicFile& f, const char* header, std::size_t header_size, std::size_t n,
                  Fill&& fill) noexcept;

  VoxelSnapshotExchange* exchange_;
  const VoxelHash* map_;
  const Stage* upstream_;
  TimeNs period_ns_, next_ns_ = 0;
  bool requested_ = false;
  ClusterFilter clusters_;
  std::unique_ptr<char[]> staging_;  // records on their way to write()
  std::size_t staging_size_;
  AtomicFile ply_, pcd_, map_ply_;
  std::atomic<std::uint64_t> written_{0}, failed_{0}, last_voxels_{0};
  std::atomic<TimeNs> last_write_ns_{0};
  char error_[320] = "";
  int failed_reason_ = 0;
};

}  // namespace echosight
