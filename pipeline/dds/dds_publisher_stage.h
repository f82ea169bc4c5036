#pragma once
// DdsPublisherStage: puts the pipeline on DDS for the glasses (topics and QoS: docs/dds.md).
// Thread: "dds_publisher" ([threads.dds_publisher]). Inputs: a tap ring the voxel hash stage
// copies every inserted batch into (try_push: when this stage falls behind, batches are skipped
// and counted as voxel_hash tap_full, acquisition never waits on DDS), and a voxel snapshot
// exchange it asks for a copy of the map at dds.scene_rate_hz.
// Per step, in order: one per-frame batch (PointCloud2 rt/echosight/frame_points, published
// straight from the ring slot, plus the probe pose and, with dds.frame_trace, its stage stamps),
// else one inference result (segmentation, then completed object: taken from the worker's
// InferenceResults slots, attach_inference), else a due scene, else a due status (1 Hz).
// The scene's label field is the newest segmentation's label of each voxel (by key,
// voxel_labels.h); results are stamped with the capture time of the newest frame in the
// snapshot they came from, so a reader's receipt time minus the stamp is capture -> result.
// Finishes when the tap and the inference link are both closed and drained.
//
// Allocation: our side allocates nothing after construction (every sample points into buffers
// sized here from the config: the ring slot, the scene buffer for max_voxels, fixed stage/ring
// tables). Cyclone's dds_write itself allocates a serialised copy of each sample (serdata) and
// its history entry; the C API has no way to serialise into caller memory for sequence types
// (loans exist only for fixed-size types over shared memory), so those allocations remain.
#include <Eigen/Geometry>
#include <array>
#include <memory>
#include <vector>

#include "pipeline/dds/dds_entity.h"
#include "pipeline/dds/dds_params.h"
#include "pipeline/dds/dds_security.h"
#include "pipeline/dds/point_layout.h"
#include "pipeline/dds/topics.h"
#include "pipeline/dds/wall_clock.h"
#include "pipeline/messages/inference_results.h"
#include "pipeline/messages/pipeline_status_msg.h"
#include "pipeline/messages/point_batch_msg.h"
#include "pipeline/runtime/latest_value.h"
#include "pipeline/runtime/stage.h"
#include "pipeline/voxel/cluster_filter.h"
#include "pipeline/voxel/voxel_hash.h"
#include "pipeline/voxel/voxel_labels.h"
#include "pipeline/voxel/voxel_snapshot.h"

namespace echosight::dds {

// What the publisher reads, all made for it by the stage graph before start (DdsOutput wires
// them: pipeline/apps/dds_output.h); it never sees the graph itself.
struct DdsPublisherInputs {
  SpscRing<PointBatchMsg>* tap = nullptr;            // every batch the voxel hash stage inserted
  VoxelSnapshotExchange* exchange = nullptr;         // map snapshots on request
  LatestValue<PipelineStatusMsg>* status = nullptr;  // the graph's status samples
  const Stage* upstream = nullptr;                   // the voxel hash stage (finished flag)
  const VoxelHash* final_map = nullptr;              // read in finish() once upstream finished
  ClusterCue clusters;  // the scene holds the clusters that pass these cues (cluster_filter.h)
  Eigen::Isometry3d probe_to_flange = Eigen::Isometry3d::Identity();
};

// The participant for params: plain, or secured (throws when the identity is incomplete).
Participant make_participant(const DdsPublisherParams& params);

class DdsPublisherStage final : public Stage {
 public:
  // Creates the participant, topics and writers (throws std::runtime_error on a DDS error).
  DdsPublisherStage(const DdsPublisherParams& params, const DdsPublisherInputs& inputs);
  Step step() noexcept override;
  void finish() noexcept override;
  TimeNs idle_wait_ns() const noexcept override { return 10'000'000; }

  std::uint64_t batches_published() const noexcept {
    return batches_.load(std::memory_order_relaxed);
  }
  std::uint64_t scenes_published() const noexcept {
    return scenes_.load(std::memory_order_relaxed);
  }
  std::uint64_t status_published() const noexcept {
    return statuses_.load(std::memory_order_relaxed);
  }
  std::uint64_t write_errors() const noexcept { return counters_.drops(write_failed_); }
  std::uint32_t frame_readers() const noexcept { return frame_writer_.matched(); }
  std::uint64_t segmentations_published() const noexcept {
    return segmentations_.load(std::memory_order_relaxed);
  }

  std::uint64_t completions_published() const noexcept {
    return completions_.load(std::memory_order_relaxed);
  }
  // Before start: the segmentation worker's results, written from this stage's thread (the
  // status topic's inference_budget_used comes from its cycle reports).
  void attach_inference(InferenceResults* results) noexcept;

 private:
  void publish_batch(const PointBatchMsg& b) noexcept;
  void publish_trace(const PointBatchMsg& b, TimeNs t_write) noexcept;
  void publish_scene(const VoxelSnapshot& s) noexcept;
  void publish_scene_points(std::size_t n, TimeNs t_ns) noexcept;  // scene_points_[0, n)
  void publish_status(TimeNs now) noexcept;
  bool publish_inference() noexcept;  // one result, if one is waiting
  void publish_segmentation(const SegmentationMsg& msg) noexcept;
  void publish_completion(const CompletedObjectMsg& msg) noexcept;
  void count_write(dds_return_t rc) noexcept;

  DdsPublisherParams params_;
  SpscRing<PointBatchMsg>* tap_;
  VoxelSnapshotExchange* exchange_;
  LatestValue<PipelineStatusMsg>* status_;
  const Stage* upstream_;
  const VoxelHash* final_map_;
  Eigen::Isometry3d probe_to_flange_;
  WallClock wall_;
  int write_failed_ = 0;

  Participant participant_;
  Topic frame_topic_, scene_topic_, pose_topic_, status_topic_, detected_topic_, completed_topic_,
      segmentation_topic_, completed_cloud_topic_, trace_topic_;
  Writer<sensor_msgs_msg_dds__PointCloud2_> frame_writer_, scene_writer_;
  Writer<geometry_msgs_msg_dds__PoseStamped_> pose_writer_;
  Writer<echosight_msg_dds__PipelineStatus_> status_writer_;
  Writer<echosight_msg_dds__FrameTrace_> trace_writer_;  // only with params.frame_trace
  // detected_objects, segmentation and completed_objects: the worker's results.
  Writer<echosight_msg_dds__DetectedObjects_> detected_writer_;
  Writer<echosight_msg_dds__CompletedObjects_> completed_writer_;
  Writer<sensor_msgs_msg_dds__PointCloud2_> segmentation_writer_;
  Writer<sensor_msgs_msg_dds__PointCloud2_>
      completed_cloud_writer_;  // rt/echosight/completed_object
  // The inference results' sample buffers.
  sensor_msgs_msg_dds__PointField_ label_fields_[std::size(kLabelPointFields)];
  sensor_msgs_msg_dds__PointCloud2_ seg_msg_{};
  std::unique_ptr<LabelPoint[]> label_points_;
  echosight_msg_dds__DetectedObject_ detected_object_{};
  echosight_msg_dds__DetectedObjects_ detected_msg_{};
  sensor_msgs_msg_dds__PointField_ completed_fields_[std::size(kCompletedPointFields)];
  echosight_msg_dds__CompletedObject_ completed_object_{};
  echosight_msg_dds__CompletedObjects_ completed_msg_{};
  std::vector<CompletedPoint> completed_points_;  // sized in attach_inference
  VoxelLabels scene_labels_;  // the newest segmentation's labels, for the scene's label field
  std::atomic<std::uint64_t> segmentations_{0}, completions_{0};
  InferenceResults* results_ = nullptr;

  sensor_msgs_msg_dds__PointField_ frame_fields_[std::size(kFramePointFields)];
  sensor_msgs_msg_dds__PointField_ scene_fields_[std::size(kScenePointFields)];
  sensor_msgs_msg_dds__PointCloud2_ frame_msg_{};
  sensor_msgs_msg_dds__PointCloud2_ scene_msg_{};
  geometry_msgs_msg_dds__PoseStamped_ pose_msg_{};
  echosight_msg_dds__FrameTrace_ trace_msg_{};
  echosight_msg_dds__PipelineStatus_ status_msg_{};
  std::unique_ptr<ScenePoint[]> scene_points_;
  std::unique_ptr<ClusterFilter> clusters_;  // sized for the exchange's / the final map's voxels
  std::size_t scene_capacity_ = 0;

  std::array<echosight_msg_dds__StageStatus_, PipelineStatusMsg::kMaxStages> stage_status_{};
  std::array<std::uint64_t, PipelineStatusMsg::kMaxStages> prev_in_{};
  std::array<echosight_msg_dds__RingStatus_, PipelineStatusMsg::kMaxRings + 1> ring_status_{};
  std::array<echosight_msg_dds__Counter_, PipelineStatusMsg::kMaxCounters> counter_status_{};

  TimeNs scene_period_ns_, status_period_ns_;
  TimeNs next_scene_ns_ = 0, next_status_ns_ = 0, prev_status_ns_ = 0;
  std::uint64_t last_epoch_ = 0;
  std::uint64_t last_voxels_ = 0;
  bool scene_requested_ = false;
  std::atomic<std::uint64_t> batches_{0}, scenes_{0}, statuses_{0};
};

}  // namespace echosight::dds
