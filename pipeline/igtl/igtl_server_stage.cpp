#include "pipeline/igtl/igtl_server_stage.h"

#include <igtlImageMessage.h>
#include <igtlTransformMessage.h>

#include <cmath>
#include <cstring>

namespace echosight {

struct IgtlServerStage::Messages {
  igtl::ImageMessage::Pointer image = igtl::ImageMessage::New();
  igtl::TransformMessage::Pointer transform = igtl::TransformMessage::New();
  igtl::TimeStamp::Pointer stamp = igtl::TimeStamp::New();
};

namespace {

// A monotonic ns stamp as OpenIGTLink's seconds + fraction.
void set_stamp(igtl::TimeStamp* t, TimeNs ns) {
  t->SetTime(static_cast<igtlUint32>(ns / kNsPerSecond),
             static_cast<igtlUint32>(ns % kNsPerSecond));
}

// Affine (metres) -> igtl 4x4 (mm translation).
void to_igtl(const Eigen::Affine3d& a, igtl::Matrix4x4& m) {
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) m[r][c] = static_cast<float>(a.linear()(r, c));
    m[r][3] = static_cast<float>(a.translation()(r) * 1000.0);
  }
  m[3][0] = m[3][1] = m[3][2] = 0.f;
  m[3][3] = 1.f;
}

Eigen::Affine3d tracked_to_base(const FrameHeader& h) {
  Eigen::Affine3d t = Eigen::Affine3d::Identity();
  const double* q = h.tracked_to_base_xyzw;
  t.linear() = Eigen::Quaterniond(q[3], q[0], q[1], q[2]).normalized().toRotationMatrix();
  t.translation() =
      Eigen::Vector3d(h.tracked_to_base_position_m[0], h.tracked_to_base_position_m[1],
                      h.tracked_to_base_position_m[2]);
  return t;
}

}  // namespace

IgtlServerStage::IgtlServerStage(const IgtlParams& params, const IgtlInputs& in)
    : Stage("igtl"),
      params_(params),
      in_(in),
      clients_(params.bind, params.port, params.max_clients,
               static_cast<std::size_t>(params.client_buffer_mib * 1048576.0)),
      msg_(std::make_unique<Messages>()),
      cloud_(params.cloud_name, static_cast<std::size_t>(params.cloud_max_points)),
      image_period_ns_(params.image_rate_hz > 0 ? ns_from_seconds(1.0 / params.image_rate_hz) : 0),
      cloud_period_ns_(ns_from_seconds(params.cloud_period_s)),
      cloud_reader_(in.scenes, cloud_period_ns_) {
  igtl::ImageMessage* img = msg_->image;
  img->SetDeviceName(params_.image_name.c_str());
  img->SetDimensions(in_.width, in_.height, 1);
  img->SetScalarTypeToUint8();
  img->SetEndian(igtl::ImageMessage::ENDIAN_LITTLE);
  img->SetCoordinateSystem(igtl::ImageMessage::COORDINATE_RAS);
  // The pixel spacing is fixed by the calibration: the lengths of ImageToFlange's columns.
  const Eigen::Matrix3d l = in_.image_to_flange.linear();
  img->SetSpacing(static_cast<float>(l.col(0).norm() * 1000.0),
                  static_cast<float>(l.col(1).norm() * 1000.0), 1.f);
  img->AllocateScalars();
  msg_->transform->SetDeviceName(params_.transform_name.c_str());
}

IgtlServerStage::~IgtlServerStage() = default;

void IgtlServerStage::send_frame(const FrameHeader& h, const std::uint8_t* grey) noexcept {
  const Eigen::Affine3d t2b = tracked_to_base(h);
  set_stamp(msg_->stamp, h.t_capture_ns);
  igtl::Matrix4x4 m;
  to_igtl(t2b * in_.probe_to_flange, m);
  msg_->transform->SetMatrix(m);
  msg_->transform->SetTimeStamp(msg_->stamp);
  msg_->transform->Pack();
  clients_.broadcast(msg_->transform->GetPackPointer(),
                     static_cast<std::size_t>(msg_->transform->GetPackSize()));
  transforms_.fetch_add(1, std::memory_order_relaxed);
  if (grey == nullptr) return;
  // IMAGE: unit axes and the image's centre (OpenIGTLink's origin), mm.
  const Eigen::Affine3d i2b = t2b * in_.image_to_flange;
  const Eigen::Matrix3d l = i2b.linear();
  const Eigen::Vector3d ti = l.col(0).normalized(), tj = l.col(1).normalized();
  const Eigen::Vector3d tk = ti.cross(tj);
  const Eigen::Vector3d centre =
      i2b * Eigen::Vector3d(0.5 * (in_.width - 1), 0.5 * (in_.height - 1), 0.0) * 1000.0;
  igtl::Matrix4x4 im;
  for (int r = 0; r < 3; ++r) {
    im[r][0] = static_cast<float>(ti(r));
    im[r][1] = static_cast<float>(tj(r));
    im[r][2] = static_cast<float>(tk(r));
    im[r][3] = static_cast<float>(centre(r));
  }
  im[3][0] = im[3][1] = im[3][2] = 0.f;
  im[3][3] = 1.f;
  igtl::ImageMessage* img = msg_->image;
  img->SetMatrix(im);
  img->SetTimeStamp(msg_->stamp);
  std::memcpy(img->GetScalarPointer(), grey,
              static_cast<std::size_t>(in_.width) * static_cast<std::size_t>(in_.height));
  img->Pack();
  clients_.broadcast(img->GetPackPointer(), static_cast<std::size_t>(img->GetPackSize()));
  images_.fetch_add(1, std::memory_order_relaxed);
}

void IgtlServerStage::send_cloud(const VoxelSnapshot& s) noexcept {
  struct View {
    const Voxel* voxels;
    std::size_t stride;
  };
  const std::size_t max = cloud_.max_points();
  const View view{s.voxels.get(), s.count > max ? (s.count + max - 1) / max : 1};
  const std::size_t n = (s.count + view.stride - 1) / view.stride;
  const std::size_t size = cloud_.pack(
      s.t_newest_capture_ns ? s.t_newest_capture_ns : s.t_copied_ns, n,
      [](const void* ctx, std::size_t i, float* xyz) {
        const View& v = *static_cast<const View*>(ctx);
        const Voxel& vox = v.voxels[i * v.stride];
        for (int k = 0; k < 3; ++k) xyz[k] = vox.mean[k] * 1000.f;
      },
      &view);
  if (size == 0) return;  // an empty map: nothing to show (and an empty POLYDATA trips readers)
  clients_.broadcast(cloud_.data(), size);
  clouds_.fetch_add(1, std::memory_order_relaxed);
}

Stage::Step IgtlServerStage::step() noexcept {
  bool worked = clients_.poll();
  const TimeNs now = monotonic_ns();
  const bool anyone = clients_.connected() > 0;
  // Pair each frame's points (its pose) with its image copy by frame number; frames the
  // synchronizer dropped have no points, and their copies are let go.
  for (int n = 0; n < 16; ++n) {
    PointBatchMsg* b = in_.points ? in_.points->front() : nullptr;
    if (b == nullptr) break;
    const std::uint64_t seq = b->header.frame_seq;
    const std::uint8_t* grey = nullptr;
    std::uint32_t slot = 0;
    bool have_copy = false;
    while (in_.frames) {
      FrameMsg* f = in_.frames->ring.front();
      if (f == nullptr || f->seq > seq) break;
      if (f->seq == seq) {
        grey = in_.frames->copies.slot(f->slot);
        slot = f->slot;
        have_copy = true;
        in_.frames->ring.pop();
        break;
      }
      (void)in_.frames->copies.free_ring().try_push(f->slot);
      in_.frames->ring.pop();
    }
    if (anyone) {
      const bool image_due = image_period_ns_ > 0 && now >= next_image_ns_;
      if (image_due && grey) next_image_ns_ = now + image_period_ns_;
      send_frame(b->header, image_due ? grey : nullptr);
    }
    if (have_copy) (void)in_.frames->copies.free_ring().try_push(slot);
    in_.points->pop();
    counters_.count_in();
    counters_.count_out();
    worked = true;
  }
  const bool done = in_.upstream == nullptr || in_.upstream->finished.load();
  if (in_.scenes && cloud_period_ns_ > 0) {
    if (const VoxelSnapshot* s = cloud_reader_.poll(now, anyone && !done)) {
      if (anyone) send_cloud(*s);
      worked = true;
    }
  }
  if (worked) return Step::kWorked;
  const bool drained = (!in_.points || in_.points->drained());
  if (drained && done) {
    // Let the last messages go out before the thread ends (bounded: a stalled client is
    // dropped by the buffer, not waited for).
    for (int i = 0; i < 200 && clients_.poll(); ++i) {
    }
    return Step::kFinished;
  }
  return Step::kIdle;
}

}  // namespace echosight
