#pragma once
// ClusterFilter: the evidence map's spatial cue (issue #22). A surface, a wire or an object
// seen by a sweep leaves a connected set of output voxels; an echo from something floating (a
// particle alive for a frame or three while the slice moves a millimetre a frame) leaves a
// streak of a few voxels with nothing around it. The filter keeps the voxels of 26-connected
// clusters of at least min_cluster output voxels and leaves the rest out of what is published
// and written; the map itself keeps them (a later frame may join them to a surface).
//
// The persistence cue (min_persistent > 0) asks more of a cluster: at least min_persistent of its
// voxels must have been hit by frames persistent_frames or more apart. A fish swimming through
// the fan leaves a trail of hundreds of voxels, but as it moves each of them is hit by one or two
// consecutive frames; a static surface is hit again by the next frames while the slice passes
// over it, and by later passes (docs/accuracy.md "Turbid water").
//
// It runs on the consumer's side (the output writer, the DDS publisher, the worker), on a
// snapshot or on the final map, never on the voxel hash stage's thread: labelling a map costs
// ~26 lookups per voxel, which would hold up the acquisition path.
// Contract: construction allocates tables for max_voxels (only the index lists when both cues
// are off); apply() / apply_map() allocate nothing and are noexcept; one
// thread at a time. kept() stays valid until the next call.
#include <cstddef>
#include <cstdint>
#include <memory>

#include "pipeline/voxel/occupancy_params.h"
#include "pipeline/voxel/voxel_hash.h"

namespace echosight {

class ClusterFilter {
 public:
  ClusterFilter(std::size_t max_voxels, const ClusterCue& cue);
  // The size cue alone (tests, and consumers that set no persistence).
  ClusterFilter(std::size_t max_voxels, int min_cluster)
      : ClusterFilter(max_voxels, ClusterCue{min_cluster, 0, 2}) {}

  // voxels[0, n) (n <= max_voxels): fills kept() with the indices of those in clusters that
  // pass both cues, in order; returns how many.
  std::size_t apply(const Voxel* voxels, std::size_t n) noexcept;
  // The same over those of voxels[0, n) that are output voxels of map (is_output: a snapshot
  // of every stored voxel, the checkpoint's), indices into voxels.
  std::size_t apply_output(const Voxel* voxels, std::size_t n, const VoxelHash& map) noexcept;
  // The same over the output voxels of a map (is_output), indices into stored(i).
  std::size_t apply_map(const VoxelHash& map) noexcept;
  const std::uint32_t* kept() const noexcept { return kept_.get(); }
  int min_cluster() const noexcept { return cue_.min_cluster; }
  const ClusterCue& cue() const noexcept { return cue_; }
  std::size_t max_voxels() const noexcept { return max_; }
  // Voxels left out by the last call (in clusters below min_cluster, or with too few persistent
  // voxels); left_out_transient() is those of them in clusters large enough but transient.
  std::size_t left_out() const noexcept { return left_out_; }
  std::size_t left_out_transient() const noexcept { return left_out_transient_; }

 private:
  template <class VoxelAt>
  std::size_t run(std::size_t n, VoxelAt voxel_at, const std::uint32_t* source_index) noexcept;
  std::uint32_t find(std::uint32_t a) noexcept;
  std::size_t max_;
  ClusterCue cue_;
  std::size_t mask_;
  std::unique_ptr<std::uint64_t[]> table_keys_;  // open addressing, key -> compact index
  std::unique_ptr<std::uint32_t[]> table_idx_;
  std::unique_ptr<std::uint32_t[]> used_;    // slots filled by this call (to clear them)
  std::unique_ptr<std::uint64_t[]> keys_;    // compact index -> key
  std::unique_ptr<std::uint32_t[]> source_;  // compact index -> stored(i) (apply_map)
  std::unique_ptr<std::uint32_t[]> parent_, size_;
  std::unique_ptr<std::uint32_t[]> persistent_;  // per root: persistent voxels in its cluster
  std::unique_ptr<std::uint32_t[]> kept_;
  std::size_t left_out_ = 0, left_out_transient_ = 0;
};

}  // namespace echosight
