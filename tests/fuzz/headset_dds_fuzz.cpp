// Fuzz target: the DDS samples echosight-headset reads (docs/dds.md), as they arrive from the
// network. Any participant on the domain can publish on the daemon's topics, so each sample is
// outside input. The input's first byte picks the topic (frame points, scene, probe pose,
// status, frame trace, segmentation, detected objects, completed objects); the rest is the
// serialized payload (CDR encapsulation header first). The results are also drawn (the
// renderer must draw any label, and skip what the scene refused).
// It goes the way a received sample goes: Cyclone's own check and deserialisation
// (ddsi_serdata_from_ser_iov normalises, i.e. validates, the CDR; ddsi_serdata_to_sample
// builds the sample), then the headset's handling (HeadsetScene, FrameTraceJoin, pose_from,
// the status log line). A payload Cyclone refuses never reaches a reader and stops there.
//
// The types' serialisers come from Cyclone itself: a topic per type on a local participant
// (loopback profile), one sample written and taken back as serialized data, whose type is the
// one a reader of the topic uses.
#include <dds/dds.h>
#include <dds/ddsi/ddsi_serdata.h>
#include <dds/ddsi/ddsi_sertype.h>

#include <cstdio>
#include <cstdlib>
#include <cstring>

#include "echosight.h"
#include "pipeline/dds/wall_clock.h"
#include "pipeline/headset/frame_trace_join.h"
#include "pipeline/headset/headset_render.h"
#include "pipeline/headset/headset_samples.h"
#include "pipeline/headset/headset_scene.h"
#include "ros2_types.h"
#include "tests/fuzz/fuzz_support.h"

namespace {

using namespace echosight;

enum Kind { kFrame, kScene, kPose, kStatus, kTrace, kSegmentation, kDetected, kCompleted, kKinds };

const ddsi_sertype* sertype_of(dds_entity_t participant, const dds_topic_descriptor_t* desc,
                               const char* topic, const void* sample) {
  const dds_entity_t t = dds_create_topic(participant, desc, topic, nullptr, nullptr);
  const dds_entity_t r = dds_create_reader(participant, t, nullptr, nullptr);
  const dds_entity_t w = dds_create_writer(participant, t, nullptr, nullptr);
  ddsi_serdata* sd = nullptr;
  dds_sample_info_t info;
  if (t < 0 || r < 0 || w < 0 || dds_write(w, sample) < 0 ||
      dds_takecdr(r, &sd, 1, &info, DDS_ANY_STATE) != 1) {
    std::fprintf(stderr, "headset_dds fuzz: cannot set up topic %s\n", topic);
    std::abort();  // the harness cannot run: not a finding
  }
  const ddsi_sertype* type = sd->type;  // the topic keeps it alive
  ddsi_serdata_unref(sd);
  return type;
}

struct Types {
  const ddsi_sertype* of[kKinds] = {};
  std::FILE* devnull = nullptr;
  Types() {
    if (!std::getenv("CYCLONEDDS_URI"))
      ::setenv("CYCLONEDDS_URI", "file://" ECHOSIGHT_DDS_PROFILE, 1);
    const dds_entity_t pp = dds_create_participant(DDS_DOMAIN_DEFAULT, nullptr, nullptr);
    if (pp < 0) std::abort();
    char empty[] = "";
    sensor_msgs_msg_dds__PointCloud2_ cloud{};
    cloud.header.frame_id = empty;
    geometry_msgs_msg_dds__PoseStamped_ pose{};
    pose.header.frame_id = empty;
    echosight_msg_dds__PipelineStatus_ status{};
    status.header.frame_id = empty;
    echosight_msg_dds__FrameTrace_ trace{};
    echosight_msg_dds__DetectedObjects_ detected{};
    detected.header.frame_id = empty;
    echosight_msg_dds__CompletedObjects_ completed{};
    completed.header.frame_id = empty;
    of[kFrame] = of[kScene] =
        sertype_of(pp, &sensor_msgs_msg_dds__PointCloud2__desc, "fuzz_cloud", &cloud);
    of[kPose] = sertype_of(pp, &geometry_msgs_msg_dds__PoseStamped__desc, "fuzz_pose", &pose);
    of[kStatus] = sertype_of(pp, &echosight_msg_dds__PipelineStatus__desc, "fuzz_status", &status);
    of[kTrace] = sertype_of(pp, &echosight_msg_dds__FrameTrace__desc, "fuzz_trace", &trace);
    of[kSegmentation] = of[kScene];
    of[kDetected] =
        sertype_of(pp, &echosight_msg_dds__DetectedObjects__desc, "fuzz_detected", &detected);
    of[kCompleted] =
        sertype_of(pp, &echosight_msg_dds__CompletedObjects__desc, "fuzz_completed", &completed);
    devnull = std::fopen("/dev/null", "w");
    if (!devnull) std::abort();
  }
};

// A small view looking down on the fuzz clouds' corner of the base frame.
headset::Camera small_camera() {
  return headset::overhead_camera(Eigen::Vector3d(0.05, 0.02, 0.03), 0.3, 64, 48, 60);
}

void handle(Kind kind, const void* sample, std::FILE* devnull) {
  headset::HeadsetScene scene;
  headset::FrameTraceJoin join;
  switch (kind) {
    case kFrame: {
      const auto& c = *static_cast<const sensor_msgs_msg_dds__PointCloud2_*>(sample);
      scene.on_frame(c);
      join.add_batch(dds::from_ros_time(c.header.stamp), 0);
      (void)scene.points();
      break;
    }
    case kScene:
      scene.on_scene(*static_cast<const sensor_msgs_msg_dds__PointCloud2_*>(sample));
      (void)scene.points();
      break;
    case kPose:
      scene.on_probe_pose(headset::pose_from(
          static_cast<const geometry_msgs_msg_dds__PoseStamped_*>(sample)->pose));
      break;
    case kStatus:
      headset::write_status_line(devnull,
                                 *static_cast<const echosight_msg_dds__PipelineStatus_*>(sample));
      break;
    case kTrace: {
      const auto& t = *static_cast<const echosight_msg_dds__FrameTrace_*>(sample);
      join.add_batch(t.capture_ns, t.write_ns);
      join.add_trace({t.frame_seq, t.capture_ns, t.grabbed_ns, t.synced_ns, t.echoed_ns,
                      t.projected_ns, t.hashed_ns, t.write_ns, t.points});
      (void)join.take_joined();
      break;
    }
    case kSegmentation:
      (void)scene.on_segmentation(*static_cast<const sensor_msgs_msg_dds__PointCloud2_*>(sample));
      (void)headset::render_view(scene, small_camera(), {});
      break;
    case kDetected:
      (void)scene.on_detected(*static_cast<const echosight_msg_dds__DetectedObjects_*>(sample));
      (void)headset::render_view(scene, small_camera(), {});
      break;
    case kCompleted:
      (void)scene.on_completed(*static_cast<const echosight_msg_dds__CompletedObjects_*>(sample));
      (void)headset::render_view(scene, small_camera(), {});
      break;
    case kKinds:
      break;
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static Types types;
  // The kind byte and at least the 4-byte encapsulation header (the receive path drops
  // anything shorter before it gets here).
  if (size < 5) return 0;
  const Kind kind = static_cast<Kind>(data[0] % kKinds);
  const ddsi_sertype* type = types.of[kind];
  ddsrt_iovec_t iov;
  iov.iov_base = const_cast<std::uint8_t*>(data + 1);
  iov.iov_len = size - 1;
  ddsi_serdata* sd = ddsi_serdata_from_ser_iov(type, SDK_DATA, 1, &iov, size - 1);
  if (!sd) return 0;
  void* sample = ddsi_sertype_alloc_sample(type);
  if (ddsi_serdata_to_sample(sd, sample, nullptr, nullptr)) handle(kind, sample, types.devnull);
  ddsi_sertype_free_sample(type, sample, DDS_FREE_ALL);
  ddsi_serdata_unref(sd);
  return 0;
}
