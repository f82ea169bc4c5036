#pragma once
// SegmentationMsg: one segmentation cycle's result. Producer: the segmentation worker
// (inference/worker/). Consumer: a SegmentationSink; in echosightd that is InferenceResults
// (inference_results.h), which copies it into a preallocated slot for the DDS publisher's thread
// (rt/echosight/segmentation and rt/echosight/detected_objects). The pointers stay valid only
// during the sink call.
#include <cstddef>
#include <cstdint>

#include "pipeline/runtime/clock.h"

namespace echosight {

struct SegmentedObject {
  std::uint32_t id = 0;
  std::uint32_t label = 0;  // the majority part label of its points (inference/seg_classes.h)
  float score = 0;          // fraction of its points whose part belongs to that label's family
  float centroid[3] = {0, 0, 0};  // metres, base frame
  float extent[3] = {0, 0, 0};    // axis-aligned box size, metres
  std::size_t points = 0;
};

struct SegmentationMsg {
  std::uint64_t cycle = 0;               // 1, 2, ... per published result
  std::uint64_t snapshot_epoch = 0;      // the voxel snapshot it labelled
  TimeNs t_snapshot_ns = 0;              // when that snapshot was copied
  TimeNs t_capture_ns = 0;               // capture stamp of the newest frame in it
  std::size_t count = 0;                 // region points
  const float* xyz = nullptr;            // count x 3, metres, base frame (voxel means)
  const std::uint8_t* labels = nullptr;  // count labels
  // count voxel keys (VoxelHash::Voxel::key) of the region points: a consumer labels the voxels
  // of its own snapshot or map by key (voxel_labels.h).
  const std::uint64_t* keys = nullptr;
  const SegmentedObject* objects = nullptr;
  std::size_t object_count = 0;
};

// The completed object of interest (issue #7): the object a segmentation cycle cut out, after
// the multi-view completion network filled in what the sensor never saw.
struct CompletedObjectMsg {
  std::uint64_t cycle = 0;           // the SegmentationMsg cycle it completes
  std::uint64_t snapshot_epoch = 0;  // the voxel snapshot it came from
  TimeNs t_snapshot_ns = 0;
  TimeNs t_capture_ns = 0;       // capture stamp of the newest frame in that snapshot
  std::uint32_t id = 0;          // SegmentedObject::id
  std::uint32_t label = 0;       // SegmentedObject::label
  std::size_t input_points = 0;  // the object's points given to the network
  std::size_t count = 0;         // completed points
  const float* xyz = nullptr;    // count x 3, metres, base frame
  // count part labels (that of the nearest measured point) and count flags: 1 = a measured
  // point of the object, 0 = inferred by the completion (ObjectCompleter::measured()).
  const std::uint8_t* labels = nullptr;
  const std::uint8_t* measured = nullptr;
};

// One worker cycle's accounting, published or not (a budget miss is reported too): what the
// status topic says of the worker.
struct WorkerCycleMsg {
  std::uint64_t cycles = 0;         // cycles run so far
  std::uint64_t published = 0;      // of them published
  std::uint64_t budget_misses = 0;  // of them over the budget
  double budget_s = 0;              // the budget the cycle was judged by
  double budget_used = 0;           // the cycle's compute time over that budget (1.0: all of it)
};

// A command to the worker from the main thread (SIGHUP's reload), carried by an SpscRing the
// worker drains at the start of each step.
struct WorkerCommand {
  enum class Kind : std::uint8_t { kSetBudget };
  Kind kind = Kind::kSetBudget;
  double value = 0;  // kSetBudget: inference.budget_s, seconds
};

// Called on the worker's thread; must not block, allocate or throw. close() comes once, after
// the worker's last result.
class SegmentationSink {
 public:
  virtual ~SegmentationSink() = default;
  virtual void publish_segmentation(const SegmentationMsg& msg) noexcept = 0;
  virtual void publish_completion(const CompletedObjectMsg& msg) noexcept = 0;
  virtual void report_cycle(const WorkerCycleMsg&) noexcept {}
  virtual void close() noexcept {}
};

}  // namespace echosight
