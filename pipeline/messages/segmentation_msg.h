#pragma once
// SegmentationMsg: one segmentation cycle's result. Producer: the segmentation worker
// (inference/worker/). Consumer: a SegmentationSink (the DDS publisher: rt/echosight/segmentation
// and rt/echosight/detected_objects). The pointers stay valid only during the sink call.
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
  std::size_t count = 0;                 // region points
  const float* xyz = nullptr;            // count x 3, metres, base frame (voxel means)
  const std::uint8_t* labels = nullptr;  // count labels
  const SegmentedObject* objects = nullptr;
  std::size_t object_count = 0;
};

// The completed object of interest (issue #7): the object a segmentation cycle cut out, after
// the multi-view completion network filled in what the sensor never saw.
struct CompletedObjectMsg {
  std::uint64_t cycle = 0;           // the SegmentationMsg cycle it completes
  std::uint64_t snapshot_epoch = 0;  // the voxel snapshot it came from
  TimeNs t_snapshot_ns = 0;
  std::uint32_t id = 0;          // SegmentedObject::id
  std::uint32_t label = 0;       // SegmentedObject::label
  std::size_t input_points = 0;  // the object's points given to the network
  std::size_t count = 0;         // completed points
  const float* xyz = nullptr;    // count x 3, metres, base frame
};

// Called on the worker's thread; must not block for long, allocate as little as the transport
// permits, and never throw.
class SegmentationSink {
 public:
  virtual ~SegmentationSink() = default;
  virtual void publish_segmentation(const SegmentationMsg& msg) noexcept = 0;
  virtual void publish_completion(const CompletedObjectMsg& msg) noexcept = 0;
};

}  // namespace echosight
