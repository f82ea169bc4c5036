#pragma once
// VoxelSnapshotExchange: hands copies of the voxel map from its owner (the voxel hash stage) to
// one reader thread (the output writer now; the DDS publisher and inference worker each get
// their own exchange) without either side ever waiting on the other or touching the live table.
//
// Protocol (two buffers sized at construction for the table's max_voxels):
//   reader: request()  -> the owner copies at its next cycle into the buffer the reader is not
//                         holding, then publishes it
//   reader: latest()   -> the newest published snapshot (or nullptr); stays valid and unchanged
//                         until the reader calls request() again
//   owner:  serve(hash, frames) at the top of each cycle; copies only when asked, so a reader
//           that never asks costs nothing. Never allocates.
#include <atomic>
#include <cstdint>
#include <memory>

#include "pipeline/runtime/clock.h"
#include "pipeline/voxel/voxel_hash.h"

namespace echosight {

struct VoxelSnapshot {
  std::unique_ptr<Voxel[]> voxels;
  std::size_t count = 0;
  std::uint64_t epoch = 0;          // 1, 2, ... in publication order
  std::uint64_t frames_in_map = 0;  // point batches inserted when copied
  TimeNs t_copied_ns = 0;
  // The capture stamp of the newest frame in the map when copied (0 before the first): what a
  // result computed from the snapshot is stamped with, so a subscriber's receipt time minus it
  // is the latency from capture to the result.
  TimeNs t_newest_capture_ns = 0;
};

class VoxelSnapshotExchange {
 public:
  // all_voxels: copy every stored voxel (a checkpoint of the whole map), not only the output.
  // buffers 1: for a reader that is done with latest() before it calls request() again (it
  // never reads while a request is pending), which halves the memory (max_voxels x 48 B).
  explicit VoxelSnapshotExchange(std::size_t max_voxels, bool all_voxels = false, int buffers = 2)
      : capacity_(max_voxels), all_voxels_(all_voxels), buffers_(buffers == 1 ? 1 : 2) {
    for (int i = 0; i < buffers_; ++i) buf_[i].voxels.reset(new Voxel[max_voxels]);
  }
  std::size_t capacity() const noexcept { return capacity_; }

  // --- reader ---
  void request() noexcept { requested_.store(true, std::memory_order_release); }
  const VoxelSnapshot* latest() const noexcept {
    const int i = published_.load(std::memory_order_acquire);
    return i < 0 ? nullptr : &buf_[i];
  }
  bool pending() const noexcept { return requested_.load(std::memory_order_acquire); }

  // --- owner ---
  bool serve(const VoxelHash& hash, std::uint64_t frames_in_map) noexcept {
    if (!requested_.load(std::memory_order_acquire)) return false;
    const int cur = published_.load(std::memory_order_relaxed);
    const int next = buffers_ == 1 ? 0 : cur == 0 ? 1 : 0;
    VoxelSnapshot& s = buf_[next];
    s.count = all_voxels_ ? hash.copy_all_to(s.voxels.get()) : hash.copy_to(s.voxels.get());
    s.epoch = ++epoch_;
    s.frames_in_map = frames_in_map;
    s.t_copied_ns = monotonic_ns();
    s.t_newest_capture_ns = hash.newest_capture_ns();
    published_.store(next, std::memory_order_release);
    requested_.store(false, std::memory_order_release);
    return true;
  }

 private:
  VoxelSnapshot buf_[2];
  std::atomic<int> published_{-1};
  std::atomic<bool> requested_{false};
  std::uint64_t epoch_ = 0;
  std::size_t capacity_;
  bool all_voxels_;
  int buffers_;
};

// The reader side on a period, for a one-buffer exchange: asks when a snapshot is due and hands
// it over only once the request is served (pending() false: never while the owner may still be
// copying into the one buffer), and only a snapshot not handed over before. The recorder's
// scenes and the OpenIGTLink server's map use it. Never allocates; one reader thread.
class PeriodicSnapshotReader {
 public:
  PeriodicSnapshotReader(VoxelSnapshotExchange* exchange, TimeNs period_ns) noexcept
      : exchange_(exchange), period_ns_(period_ns) {}

  // may_ask: whether a new request may go out now (e.g. acquisition still running, anyone to
  // send it to). Returns the new snapshot, or nullptr.
  const VoxelSnapshot* poll(TimeNs now, bool may_ask) noexcept {
    if (!requested_ && may_ask && now >= next_ns_) {
      exchange_->request();
      requested_ = true;
      next_ns_ = now + period_ns_;
    }
    if (!requested_ || exchange_->pending()) return nullptr;
    requested_ = false;
    const VoxelSnapshot* s = exchange_->latest();
    if (s == nullptr || s->epoch == epoch_) return nullptr;
    epoch_ = s->epoch;
    return s;
  }

 private:
  VoxelSnapshotExchange* exchange_;
  TimeNs period_ns_;
  TimeNs next_ns_ = 0;
  bool requested_ = false;
  std::uint64_t epoch_ = 0;
};

}  // namespace echosight
