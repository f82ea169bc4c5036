#pragma once
// IgtlServerStage: echosight as an OpenIGTLink server, the way PlusServer feeds 3D Slicer's
// OpenIGTLinkIF: every client gets
//   IMAGE     `Image_Reference`   the fan image (8-bit), placed by its ImageToReference matrix
//                                 (the probe pose at capture times ImageToFlange; mm), at most
//                                 image_rate_hz;
//   TRANSFORM `ProbeToReference`  the probe's pose for each frame used (TrackedToBase times
//                                 ProbeToFlange; mm);
//   POLYDATA  `echosight_map`     the map's output voxels as points with one vertex cell, every
//                                 cloud_period_s.
// "Reference" is the pose source's base frame (the robot base, a PLUS Reference).
//
// Thread: "igtl" ([threads.igtl]), off the acquisition core, SCHED_OTHER.
// Contract
// - Constructed on the main thread: binds the port (throws naming it), allocates the messages
//   and the clients' buffers.
// - Its inputs are a frame tap (lossy, record_taps.h), a points tap and a snapshot exchange:
//   acquisition never waits on it. A client that stalls or sends garbage is dropped and counted
//   (igtl_clients.h), never waited for.
// - step() takes no locks, allocates nothing and throws nothing: the IMAGE and TRANSFORM
//   messages are libopenigtlink's, packed in place in buffers fixed at start; POLYDATA is packed
//   by IgtlPointsPacker (igtl_points_packer.h says why not libopenigtlink's).
// - Not watched by the stall detector.
#include <Eigen/Geometry>
#include <atomic>
#include <memory>

#include "pipeline/igtl/igtl_clients.h"
#include "pipeline/igtl/igtl_params.h"
#include "pipeline/igtl/igtl_points_packer.h"
#include "pipeline/messages/point_batch_msg.h"
#include "pipeline/messages/record_taps.h"
#include "pipeline/runtime/stage.h"
#include "pipeline/voxel/voxel_snapshot.h"

namespace echosight {

struct IgtlInputs {
  FrameRecordTap* frames = nullptr;           // null: no IMAGE
  SpscRing<PointBatchMsg>* points = nullptr;  // the frames' poses (and their use)
  VoxelSnapshotExchange* scenes = nullptr;    // null: no POLYDATA
  const Stage* upstream = nullptr;            // the voxel hash stage
  Eigen::Affine3d image_to_flange = Eigen::Affine3d::Identity();  // pixels -> flange, m
  Eigen::Affine3d probe_to_flange = Eigen::Affine3d::Identity();
  int width = 0, height = 0;
};

class IgtlServerStage final : public Stage {
 public:
  IgtlServerStage(const IgtlParams& params, const IgtlInputs& in);
  ~IgtlServerStage() override;

  Step step() noexcept override;
  TimeNs idle_wait_ns() const noexcept override { return 2'000'000; }
  bool watched() const noexcept override { return false; }

  int port() const noexcept { return clients_.port(); }
  const IgtlClients& clients() const noexcept { return clients_; }
  std::uint64_t images_sent() const noexcept { return images_.load(std::memory_order_relaxed); }
  std::uint64_t transforms_sent() const noexcept {
    return transforms_.load(std::memory_order_relaxed);
  }
  std::uint64_t clouds_sent() const noexcept { return clouds_.load(std::memory_order_relaxed); }

 private:
  struct Messages;  // the libopenigtlink messages, packed in place
  void send_frame(const FrameHeader& h, const std::uint8_t* grey) noexcept;
  void send_cloud(const VoxelSnapshot& s) noexcept;

  IgtlParams params_;
  IgtlInputs in_;
  IgtlClients clients_;
  std::unique_ptr<Messages> msg_;
  IgtlPointsPacker cloud_;
  TimeNs image_period_ns_, cloud_period_ns_, next_image_ns_ = 0;
  PeriodicSnapshotReader cloud_reader_;
  std::atomic<std::uint64_t> images_{0}, transforms_{0}, clouds_{0};
};

}  // namespace echosight
