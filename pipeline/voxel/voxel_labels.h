#pragma once
// VoxelLabels: the part labels of the newest segmentation, looked up by voxel key. The worker
// labels the voxels of its own snapshot; the DDS publisher (the scene's label field) and the
// run's output files (cloud.ply's label) label the voxels of theirs, which hold voxels the
// worker never saw (new since its snapshot, or stepped over by its stride): those get 0, none,
// until the next segmentation.
// Contract: construction allocates a table for max_labels keys; assign() and label_of()
// allocate nothing and are noexcept; one thread at a time (the consumer's).
#include <cstddef>
#include <cstdint>
#include <vector>

namespace echosight {

class VoxelLabels {
 public:
  explicit VoxelLabels(std::size_t max_labels);

  // Replaces the labels with keys[i] -> labels[i], i < n (at most max_labels; the rest are
  // left out). A label of 0 is stored like any other.
  void assign(const std::uint64_t* keys, const std::uint8_t* labels, std::size_t n) noexcept;
  // The label of a voxel key; 0 when the last assign() did not hold it.
  std::uint8_t label_of(std::uint64_t key) const noexcept;
  std::size_t size() const noexcept { return size_; }
  std::size_t max_labels() const noexcept { return max_; }

 private:
  struct Slot {
    std::uint64_t key;
    std::uint32_t generation;  // the assign() that wrote it: older slots count as empty
    std::uint8_t label;
  };
  std::vector<Slot> slots_;  // power of two, at least twice max_
  std::size_t mask_, max_, size_ = 0;
  std::uint32_t generation_ = 0;
};

}  // namespace echosight
