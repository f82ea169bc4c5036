// The Cyclone profiles in pipeline/dds/profiles/ are valid Cyclone configurations: a participant
// starts with each (Cyclone rejects unknown elements and bad values at start-up).
#include <dds/dds.h>
#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <vector>

#include "pipeline/dds/point_layout.h"
#include "pipeline/dds/topics.h"
#include "tests/dds/child_process.h"

using namespace echosight::test;

namespace {

int start_headset_with(const std::string& profile, const std::string& dir) {
  ChildProcess h(
      {ECHOSIGHT_HEADSET_PATH, "--out", dir + "/hs", "--duration", "0.3", "--domain", "19"},
      dir + "/headset.log", {"CYCLONEDDS_URI=file://" + profile});
  return h.wait(30);
}

}  // namespace

TEST(DdsProfiles, LoopbackProfileStarts) {
  const std::string dir = fresh_dir("profile_lo");
  EXPECT_EQ(start_headset_with(ECHOSIGHT_DDS_PROFILE, dir), 0) << slurp(dir + "/headset.log");
}

TEST(DdsProfiles, NetworkProfileStarts) {
  const std::string dir = fresh_dir("profile_net");
  const std::string profile =
      std::string(ECHOSIGHT_SOURCE_DIR) + "/pipeline/dds/profiles/network.xml";
  const int rc = start_headset_with(profile, dir);
  const std::string log = slurp(dir + "/headset.log");
  if (rc != 0 && log.find("socket receive buffer") != std::string::npos)
    GTEST_SKIP() << "the kernel caps socket buffers below the profile's 8 MB minimum: apply "
                    "systemd/99-echosight-sockets.conf (sysctl) to run this test\n"
                 << log;
  EXPECT_EQ(rc, 0) << log;
}

// A headset that joins after the scene was written gets the whole 100k-voxel scene (2.8 MB,
// 44 fragments of the loopback profile's 64000 B) intact, by the transient-local retransmit path
// the profile tunes: every byte, the layout and the size as written. The reader runs in another
// process (this binary again, the role picked before main by the environment), so the sample
// crosses the loopback transport; two participants in one process would share Cyclone's domain
// and deliver locally. Correctness only: no timing is asserted (bench/dds_latency.cpp times it).

namespace {

constexpr int kLateJoinDomain = 44;
constexpr std::uint32_t kLateJoinPoints = 100'000;
constexpr const char* kLateJoinTopic = "rt/test/late_join_scene";

std::vector<echosight::dds::ScenePoint> late_join_scene() {
  std::vector<echosight::dds::ScenePoint> pts(kLateJoinPoints);
  for (std::uint32_t i = 0; i < kLateJoinPoints; ++i)
    pts[i] = {0.001f * static_cast<float>(i),
              -0.5f + 1e-5f * static_cast<float>(i),
              0.25f * static_cast<float>(i % 97),
              static_cast<float>(i % 255),
              i * 2654435761u,
              i % 8,
              0.5f + static_cast<float>(i % 50) / 100.f};
  return pts;
}

// The late joiner's side: takes the first scene (20 s at most) and compares it with what the
// writer wrote; exit 0: equal, 3: differs (the log says how), 4: nothing arrived.
int late_join_reader() {
  using namespace echosight::dds;
  Participant p(kLateJoinDomain);
  Topic t(p, &sensor_msgs_msg_dds__PointCloud2__desc, kLateJoinTopic);
  Reader<sensor_msgs_msg_dds__PointCloud2_> r(p, t, scene_qos());
  WaitSet ws(p);
  ws.attach_data_available(r);
  const std::vector<ScenePoint> want = late_join_scene();
  const auto bytes = static_cast<std::uint32_t>(want.size() * sizeof(ScenePoint));
  int rc = 4;
  for (int i = 0; i < 200 && rc == 4; ++i) {
    ws.wait(DDS_MSECS(100));
    r.take_each([&](const sensor_msgs_msg_dds__PointCloud2_& s, const dds_sample_info_t&) {
      if (rc != 4) return;
      rc = 3;
      std::printf("took a scene: width %u point_step %u row_step %u fields %u data %u B\n", s.width,
                  s.point_step, s.row_step, s.fields._length, s.data._length);
      if (s.width != kLateJoinPoints || s.point_step != kScenePointStep || s.row_step != bytes ||
          s.data._length != bytes || s.fields._length != std::size(kScenePointFields))
        return;
      for (std::uint32_t f = 0; f < s.fields._length; ++f)
        if (field_offset(s, kScenePointFields[f].name, kScenePointFields[f].datatype) !=
            static_cast<int>(kScenePointFields[f].offset))
          return;
      std::uint32_t first_bad = bytes;
      for (std::uint32_t b = 0; b < bytes && first_bad == bytes; ++b)
        if (s.data._buffer[b] != reinterpret_cast<const std::uint8_t*>(want.data())[b])
          first_bad = b;
      if (first_bad != bytes) {
        std::printf("bytes differ from offset %u\n", first_bad);
        return;
      }
      rc = 0;
    });
  }
  std::printf("late joiner: %s\n", rc == 0 ? "scene intact" : rc == 3 ? "scene differs" : "none");
  std::fflush(stdout);
  return rc;
}

// The reader's role, before main (gtest never starts in it).
const bool kLateJoinReaderRole = [] {
  if (std::getenv("ECHOSIGHT_TEST_LATE_JOIN_READER")) _exit(late_join_reader());
  return false;
}();

}  // namespace

TEST(DdsProfiles, LateJoinerGetsA100kSceneIntactOnTheLoopbackProfile) {
  using namespace echosight::dds;
  (void)kLateJoinReaderRole;
  const std::string dir = fresh_dir("profile_late_join");
  Participant p(kLateJoinDomain);
  Topic t(p, &sensor_msgs_msg_dds__PointCloud2__desc, kLateJoinTopic);
  Writer<sensor_msgs_msg_dds__PointCloud2_> w(p, t, scene_qos());
  std::vector<ScenePoint> pts = late_join_scene();
  sensor_msgs_msg_dds__PointField_ fields[std::size(kScenePointFields)];
  fill_fields(kScenePointFields, fields);
  sensor_msgs_msg_dds__PointCloud2_ m{};
  m.header.frame_id = const_cast<char*>(kBaseFrameId);
  m.height = 1;
  m.width = kLateJoinPoints;
  const auto n_fields = static_cast<std::uint32_t>(std::size(fields));
  m.fields = {n_fields, n_fields, fields, false};
  m.point_step = kScenePointStep;
  m.row_step = kLateJoinPoints * kScenePointStep;
  m.data = {m.row_step, m.row_step, reinterpret_cast<std::uint8_t*>(pts.data()), false};
  m.is_dense = true;
  ASSERT_EQ(w.write(m), DDS_RETCODE_OK);  // before the reader exists: it joins late
  ChildProcess reader({"/proc/self/exe"}, dir + "/reader.log",
                      {"ECHOSIGHT_TEST_LATE_JOIN_READER=1"});
  EXPECT_EQ(reader.wait(60), 0) << slurp(dir + "/reader.log");
}
