#pragma once
// Pipeline: builds the stages, rings, pool and voxel map of one run from a Config and runs them
// on the table of pinned threads.
//
//   FrameSource -> grabber --frames--> synchronizer --synced--> echo_filter --echoes-->
//   PoseSource -> pose_reader --poses--^                 |        back_projector --points-->
//   voxel_hash --points tap--> health (calib_health.enabled: the live calibration figure)
//                 pool free ring <------------------------'
//
// The graph is two tables built by the constructor: the stages (each with its row of the thread
// table, Config::threads) and the rings between them. start, stall detection, lookup, the
// counter board, the status accessors and summary.json all iterate them; extra consumers
// (add_stage) join the stage table.
//
// Contract: constructed on the main thread (allocates everything a run needs, throws
// std::runtime_error on a bad source or geometry); start() fixes the replays' time base (their
// first sample 200 ms ahead) and launches the stage threads;
// request_stop() makes the sources stop so the rest drains; join() waits for all stages.
// Counters may be read at any time; the voxel map directly only after join().
#include <atomic>
#include <cstdio>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "pipeline/config/config.h"
#include "pipeline/echo/back_projector.h"
#include "pipeline/echo/echo_filter.h"
#include "pipeline/health/calib_health_stage.h"
#include "pipeline/messages/pipeline_status_msg.h"
#include "pipeline/runtime/counter_board.h"
#include "pipeline/runtime/frame_pool.h"
#include "pipeline/runtime/latest_value.h"
#include "pipeline/runtime/stage_runner.h"
#include "pipeline/stages/back_projector_stage.h"
#include "pipeline/stages/echo_filter_stage.h"
#include "pipeline/stages/grabber_stage.h"
#include "pipeline/stages/pose_reader_stage.h"
#include "pipeline/stages/synchronizer_stage.h"
#include "pipeline/stages/voxel_hash_stage.h"
#include "pipeline/voxel/voxel_hash.h"

namespace echosight {

class Pipeline {
 public:
  // pace: play replays at their recorded rate; realtime: SCHED_FIFO threads.
  Pipeline(const Config& config, std::unique_ptr<FrameSource> frames,
           std::unique_ptr<PoseSource> poses, bool pace, bool realtime);
  ~Pipeline();

  void start();
  void request_stop() noexcept { stop_.store(true, std::memory_order_release); }
  bool finished() const noexcept;
  void join();

  // Frames accounting: in = used + dropped (by reason) + in flight.
  struct FrameTotals {
    std::uint64_t in = 0, used = 0, dropped = 0;
  };
  FrameTotals frame_totals() const;
  std::uint64_t frames_expected() const;  // 0 if unknown
  std::vector<std::string> thread_warnings() const;
  void print_stats(std::FILE* f) const;
  // summary.json (documented in docs/file-formats.md); after join().
  std::string summary_json(double wall_s, const std::string& config_path) const;
  // What a finished run writes (cloud.ply / cloud.pcd): the map's output voxels in clusters that
  // pass the cluster cues (voxel.occupancy.min_cluster, min_persistent: cluster_filter.h), in
  // insertion order; *left_out (if given) receives the output voxels of smaller clusters,
  // *left_out_transient those of large enough clusters with too few persistent voxels. Main
  // thread, after join(); allocates.
  std::vector<Voxel> output_voxels(std::size_t* left_out = nullptr,
                                   std::size_t* left_out_transient = nullptr) const;

  const VoxelHash& hash() const { return *hash_; }
  // Before start(): a checkpoint's voxels put back into the map (map_checkpoint.h), and the
  // frame numbers of this run made to follow its (the evidence counts a hit or miss once per
  // frame number). Returns the voxels restored; the rest (their key taken, the map full) are
  // counted in *refused.
  std::size_t restore_map(const std::vector<Voxel>& voxels, std::uint32_t last_frame,
                          std::size_t* refused);
  VoxelHashStage& hash_stage() { return *hash_stage_; }
  const FrameSource& frame_source() const { return *frames_; }
  const PoseSource& pose_source() const { return *poses_; }
  std::vector<const Stage*> stages() const;
  const Config& config() const { return config_; }

  // --- extra consumers (the DDS publisher, dds/); all before start() ---
  // A ring receiving a copy of every batch the voxel hash stage inserted (closed when it ends);
  // lossless: the voxel hash stage waits for room in it (only for an unpaced replay).
  SpscRing<PointBatchMsg>* add_points_tap(std::size_t depth, bool lossless = false);
  // A snapshot exchange served by the voxel hash stage.
  // all_voxels: snapshots of every stored voxel (the checkpoint writer), not only the output;
  // buffers: 2, or 1 for a reader done with each snapshot before it asks again (voxel_snapshot.h).
  VoxelSnapshotExchange* add_snapshot_exchange(bool all_voxels = false, int buffers = 2);
  // Copies of every frame the grabber passes on and of every pose the pose reader accepts, for
  // the session recorder (record_taps.h): lossless (the source waits for the recorder) when
  // the run is an unpaced replay, else a full tap loses the copy and counts it.
  FrameRecordTap* add_frame_record_tap(std::uint32_t slots);
  // Copies of the frames for a live viewer (the OpenIGTLink server): never lossless.
  FrameRecordTap* add_frame_view_tap(std::uint32_t slots);
  PoseRecordTap* add_pose_record_tap(std::size_t depth);
  // Every CAN frame the pose source receives (the bridge), or nullptr for a source with no bus.
  CanRecordTap* add_can_record_tap(std::size_t depth);
  // A stage run on its own thread (spec), started before and joined after the pipeline's own.
  void add_stage(Stage* stage, const ThreadSpec& spec);
  // A top-level summary.json object written by an extra consumer (the segmentation worker's
  // counters): json() returns the object's JSON text; called by summary_json().
  void add_summary_section(std::string key, std::function<std::string()> json);
  // A feed of status samples for one reader thread (the DDS publisher); before start().
  LatestValue<PipelineStatusMsg>* add_status_feed();

  // The status message (pipeline_status_msg.h), the graph's one report of its counters and
  // health: samples every stage, ring and named counter (stage drops by reason as
  // "<stage>.<reason>", source counters as "frames.<name>" / "poses.<name>", process memory),
  // publishes the sample on every status feed and returns it. Main thread only (the source
  // counters may allocate), after start().
  const PipelineStatusMsg& publish_status();
  // The last sample publish_status() took (main thread).
  const PipelineStatusMsg& status() const noexcept { return status_; }
  // The live calibration health monitor ([calib_health], docs/calibration.md "Live health"),
  // or nullptr when calib_health.enabled is false. Its figure() once joined.
  const CalibHealthStage* calib_health() const noexcept { return health_.get(); }
  // The stage named `name` (own or extra), or nullptr (test hooks).
  Stage* find_stage(const std::string& name);

 private:
  Config config_;
  std::unique_ptr<FrameSource> frames_;
  std::unique_ptr<PoseSource> poses_;
  std::atomic<bool> stop_{false};
  bool realtime_;
  bool pace_;

  std::unique_ptr<EchoFilter> echo_filter_;
  std::unique_ptr<BackProjector> back_projector_;
  std::unique_ptr<VoxelHash> hash_;
  std::unique_ptr<RayCarver> carver_;  // with voxel.occupancy.enabled
  std::unique_ptr<std::uint8_t[]> scratch_;

  std::unique_ptr<GrabberStage> grabber_;
  std::unique_ptr<PoseReaderStage> pose_reader_;
  std::unique_ptr<SynchronizerStage> synchronizer_;
  std::unique_ptr<EchoFilterStage> echo_stage_;
  std::unique_ptr<BackProjectorStage> back_stage_;
  std::unique_ptr<VoxelHashStage> hash_stage_;
  std::unique_ptr<CalibHealthStage> health_;  // with calib_health.enabled

  std::unique_ptr<FramePool> pool_;
  std::unique_ptr<SpscRing<FrameMsg>> frames_ring_;
  std::unique_ptr<SpscRing<PoseSample>> poses_ring_;
  std::unique_ptr<SpscRing<SyncedFrameMsg>> synced_ring_;
  std::unique_ptr<SpscRing<EchoBatchMsg>> echoes_ring_;
  std::unique_ptr<SpscRing<PointBatchMsg>> points_ring_;

  // The stage table: the six acquisition stages in pipeline order, then the extra consumers.
  struct StageNode {
    Stage* stage;
    ThreadSpec thread;
    bool own;  // one of the pipeline's own stages (false: added by add_stage)
  };
  std::vector<StageNode> nodes_;
  // The ring table, in pipeline order.
  struct RingNode {
    const char* name;
    const void* ring;
    RingStatusRow (*stat)(const char* name, const void* ring) noexcept;
  };
  template <class T>
  static RingNode ring_node(const char* name, const SpscRing<T>* ring) noexcept;
  std::vector<RingNode> ring_nodes_;
  std::vector<std::unique_ptr<StageRunner>> runners_;  // one per stage node, in table order

  std::vector<std::unique_ptr<SpscRing<PointBatchMsg>>> taps_;
  std::vector<std::unique_ptr<VoxelSnapshotExchange>> exchanges_;
  std::vector<std::unique_ptr<FrameRecordTap>> frame_taps_;
  std::unique_ptr<PoseRecordTap> pose_record_tap_;
  std::unique_ptr<CanRecordTap> can_record_tap_;
  CounterBoard board_;
  struct BoardStage {
    const Stage* stage;
    int first;  // board index of its first reason
  };
  std::vector<BoardStage> board_stages_;
  int board_frames_first_ = 0, board_frames_n_ = 0, board_poses_first_ = 0, board_poses_n_ = 0;
  int board_memory_first_ = -1;  // process.rss_kib, heap_in_use_kib, heap_free_kib
  TimeNs next_memory_ns_ = 0;
  std::vector<std::pair<std::string, std::function<std::string()>>> summary_sections_;
  std::vector<std::unique_ptr<LatestValue<PipelineStatusMsg>>> status_feeds_;
  PipelineStatusMsg status_;
  void sample_counters();
};

}  // namespace echosight
