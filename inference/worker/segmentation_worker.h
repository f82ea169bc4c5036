#pragma once
// SegmentationWorker: the budgeted PointNet worker (issue #6), a Stage on its own pinned thread
// ([threads.segmentation], config [inference]).
//
// Contract
// - Constructed on the main thread with a loaded kernel and every buffer sized from the params
//   (the region's max point count); step() allocates nothing, takes no locks, never throws.
// - Every cycle_period: asks the voxel hash stage for a snapshot (VoxelSnapshotExchange: the
//   hash stage copies at its next cycle and never waits on us), crops the region of interest
//   (voxel means inside the ROI box; the whole map when the box is empty), runs the
//   RegionSegmenter (FPS to 1024, normalise, kernel, labels carried back to every region point),
//   cuts out the object of interest (the points labelled with an object part) and hands the
//   labels and the object to the sink (DDS).
// - Budget: the cycle's compute (crop + segment + cut-out) is timed; one that exceeds budget_s
//   is a miss: counted (drop reason budget_miss) and skipped (nothing published). Periods that
//   pass while a cycle runs are not made up. A region with fewer than min_region_points points
//   is skipped (region_too_small); a larger region than max_region_points is taken at an even
//   stride down to it (counted: regions_truncated).
// - Acquisition never waits: the only link to the pipeline is the snapshot exchange.
// - Results go to the sink on this thread (in echosightd an InferenceResults: a copy into a
//   preallocated slot; the DDS writes happen on the publisher's thread); every cycle, published
//   or not, is reported (SegmentationSink::report_cycle), and close() follows the last result.
//   Commands (a new budget on SIGHUP) arrive on an SpscRing drained at the start of each step.
// - Completion (issue #7; optional, a completer given): after a published cycle whose object
//   has at least completion.min_points points, the object's points go through the multi-view
//   completion network (ObjectCompleter) and the completed cloud goes to the sink. It runs
//   only when its expected time (the last completion's, first measured at construction) fits
//   both completion.budget_s and the time left before the next cycle is due (else counted
//   completion_skipped); one that took longer than completion.budget_s is counted
//   (completion_budget_miss) and not published. Segmentation keeps its own budget and period.
// - Not watched by the stall detector (watched() false): a cycle's compute is cut off by
//   nothing, only counted as a miss when it overran, and on a starved core (the acquisition
//   stages busy flat out beside it) one cycle with completion took over 1 s (Watchdog.*,
//   2026-12-25). A slow worker costs the glasses a late result, never the scan: it must not get
//   systemd to restart the daemon. Its health shows in the status (cycles, budget misses).
// - Finishes when the upstream stage has finished; finish() then runs one last cycle on the
//   final map (read directly: the hash stage no longer writes it), so a short run still
//   publishes its result (and its completion, budget permitting, whatever the period).
#include <atomic>
#include <memory>
#include <vector>

#include "inference/completion/object_completer.h"
#include "inference/region_segmenter.h"
#include "inference/worker/segmentation_worker_params.h"
#include "pipeline/messages/segmentation_msg.h"
#include "pipeline/runtime/spsc_ring.h"
#include "pipeline/runtime/stage.h"
#include "pipeline/voxel/cluster_filter.h"
#include "pipeline/voxel/voxel_snapshot.h"

namespace echosight::seg {

class SegmentationWorker final : public Stage {
 public:
  // exchange: served by the voxel hash stage; upstream: that stage (finished flag); final_map:
  // the map read in finish() once upstream has finished (may be null); sink may be null.
  SegmentationWorker(const SegmentationWorkerParams& params, std::unique_ptr<PointNetKernel> kernel,
                     VoxelSnapshotExchange* exchange, const Stage* upstream,
                     const VoxelHash* final_map, SegmentationSink* sink,
                     std::unique_ptr<completion::ObjectCompleter> completer = nullptr);

  Step step() noexcept override;
  void finish() noexcept override;
  TimeNs idle_wait_ns() const noexcept override { return 2'000'000; }
  bool watched() const noexcept override { return false; }

  // Counters (any thread).
  std::uint64_t cycles() const noexcept { return counters_.in(); }
  std::uint64_t published() const noexcept { return counters_.out(); }
  std::uint64_t budget_misses() const noexcept { return counters_.drops(budget_miss_); }
  std::uint64_t regions_too_small() const noexcept { return counters_.drops(too_small_); }
  std::uint64_t regions_truncated() const noexcept {
    return truncated_.load(std::memory_order_relaxed);
  }
  std::uint64_t object_points() const noexcept {
    return object_points_.load(std::memory_order_relaxed);
  }
  // Before start: the ring the main thread sends commands on (WorkerCommand::kSetBudget: the
  // next cycle is judged by the new budget).
  void attach_commands(SpscRing<WorkerCommand>* commands) noexcept { commands_ = commands; }
  // The budget in force (any thread; only the worker's thread changes it).
  double budget_s() const noexcept {
    return seconds_from_ns(budget_ns_.load(std::memory_order_relaxed));
  }
  // The last cycle's compute time over the budget (1.0: all of it).
  double budget_used() const noexcept { return budget_used_.load(std::memory_order_relaxed); }
  const SegmentationWorkerParams& params() const noexcept { return params_; }

  // Completion counters (any thread); all 0 without a completer.
  bool completes() const noexcept { return completer_ != nullptr; }
  std::uint64_t completions() const noexcept { return load(completions_); }
  std::uint64_t completions_skipped() const noexcept { return load(completion_skipped_); }
  std::uint64_t completion_budget_misses() const noexcept { return load(completion_misses_); }
  std::uint64_t completed_points() const noexcept { return load(completed_points_); }
  // The last completion's time (also the warm-up's at construction), seconds.
  double completion_s() const noexcept {
    return seconds_from_ns(completion_ns_.load(std::memory_order_relaxed));
  }

 private:
  // What a cycle's results are stamped with: the snapshot's epoch, when it was copied, and the
  // capture stamp of its newest frame.
  struct Stamps {
    std::uint64_t epoch;
    TimeNs snapshot_ns, capture_ns;
  };
  // One cycle on n voxels: voxels[0, n) of a snapshot, or else the output voxels of map's
  // stored(0, n) (the final map in finish()). Returns true if published.
  bool run_cycle(const Voxel* voxels, const VoxelHash* map, std::size_t n,
                 const Stamps& at) noexcept;
  bool run_cycle_inner(const Voxel* voxels, const VoxelHash* map, std::size_t n,
                       const Stamps& at) noexcept;
  std::size_t crop(const Voxel* voxels, const VoxelHash* map, std::size_t n) noexcept;
  void cut_out(std::size_t n) noexcept;
  bool in_roi(const float* p) const noexcept;
  void count_miss(TimeNs elapsed) noexcept;
  void report() noexcept;
  void run_commands() noexcept;
  void complete(std::uint64_t cycle, const Stamps& at, bool last) noexcept;
  static std::uint64_t load(const std::atomic<std::uint64_t>& a) noexcept {
    return a.load(std::memory_order_relaxed);
  }
  static void bump(std::atomic<std::uint64_t>& a, std::uint64_t by = 1) noexcept {
    a.store(a.load(std::memory_order_relaxed) + by, std::memory_order_relaxed);
  }

  SegmentationWorkerParams params_;
  RegionSegmenter segmenter_;
  VoxelSnapshotExchange* exchange_;
  const Stage* upstream_;
  const VoxelHash* final_map_;
  SegmentationSink* sink_;
  SpscRing<WorkerCommand>* commands_ = nullptr;
  bool use_roi_ = false;
  TimeNs period_ns_;
  std::atomic<TimeNs> budget_ns_;  // written by this thread only (a kSetBudget command)
  TimeNs next_cycle_ns_ = 0;
  bool requested_ = false;
  std::uint64_t last_epoch_ = 0, published_cycles_ = 0;
  int budget_miss_ = 0, too_small_ = 0;
  std::vector<float> region_xyz_;
  std::vector<std::uint64_t> region_keys_;  // the region points' voxel keys
  std::vector<std::uint8_t> labels_;
  std::vector<float> object_xyz_;            // the cut-out object's points, for completion
  std::vector<std::uint8_t> object_labels_;  // ... and their part labels
  SegmentedObject object_;
  std::unique_ptr<completion::ObjectCompleter> completer_;
  std::atomic<std::uint64_t> completions_{0}, completion_skipped_{0}, completion_misses_{0},
      completed_points_{0};
  std::atomic<TimeNs> completion_ns_{0};
  std::atomic<std::uint64_t> truncated_{0}, object_points_{0};
  std::atomic<double> budget_used_{0};
  std::unique_ptr<ClusterFilter> clusters_;  // the spatial cue on what the worker labels
};

}  // namespace echosight::seg
