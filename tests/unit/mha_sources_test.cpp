// MhaFrameSource and MhaPoseSource over the real PLUS recordings and over damaged copies.
#include <gtest/gtest.h>
#include <unistd.h>

#include <Eigen/Geometry>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "pipeline/sources/mha_frame_source.h"
#include "pipeline/sources/mha_pose_source.h"
#include "tests/unit/plus_test_data.h"

namespace echosight {
namespace {

using test::drop_line;
using test::kNwire;
using test::kUltrasonix;
using test::replace;
using test::slurp;

namespace fs = std::filesystem;

Eigen::Matrix4d row_major(const double v[16]) {
  Eigen::Matrix4d m;
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c) m(r, c) = v[r * 4 + c];
  return m;
}

class MhaSourcesTemp : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           ("echosight_mhasrc_" + std::to_string(::getpid()) + "_" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  std::string write(const std::string& name, const std::string& bytes) {
    const std::string p = (dir_ / name).string();
    std::ofstream(p, std::ios::binary) << bytes;
    return p;
  }
  fs::path dir_;
};

TEST(MhaFrameSource, DeliversNwireFramesOnTheShiftedTimeline) {
  MhaFrameSource src(kNwire);
  EXPECT_STREQ(src.name(), "mha");
  EXPECT_EQ(src.width(), 820);
  EXPECT_EQ(src.height(), 616);
  EXPECT_FALSE(src.is_live());
  ASSERT_EQ(src.frame_count(), std::optional<std::uint64_t>(97));
  ASSERT_EQ(src.first_timestamp_ns(), std::optional<TimeNs>(345'627'957'000));
  src.set_time_shift(-345'627'957'000 + 5'000);
  std::vector<std::uint8_t> buf(820 * 616);
  TimeNs last = -1;
  for (std::uint64_t i = 0; i < 97; ++i) {
    FrameInfo info;
    ASSERT_EQ(src.read(buf.data(), &info), FrameSource::ReadResult::kFrame) << i;
    EXPECT_EQ(info.source_index, i);
    EXPECT_EQ(info.reject, FrameReject::kNone);
    if (i == 0) {
      EXPECT_EQ(info.t_capture_ns, 5'000);
    }
    if (i == 96) {
      EXPECT_EQ(info.t_capture_ns, 355'783'014'000 - 345'627'957'000 + 5'000);
    }
    EXPECT_GT(info.t_capture_ns, last);
    last = info.t_capture_ns;
  }
  FrameInfo info;
  EXPECT_EQ(src.read(buf.data(), &info), FrameSource::ReadResult::kEnd);
  EXPECT_EQ(src.read(buf.data(), &info), FrameSource::ReadResult::kEnd);
  EXPECT_STREQ(src.data_error(), "");
}

TEST(MhaFrameSource, DeliversUltrasonixFrames) {
  MhaFrameSource src(kUltrasonix);
  ASSERT_EQ(src.frame_count(), std::optional<std::uint64_t>(5));
  EXPECT_EQ(src.first_timestamp_ns(), std::optional<TimeNs>(98'000'000'000));
  std::vector<std::uint8_t> buf(820 * 616);
  int frames = 0;
  FrameInfo info;
  while (src.read(buf.data(), &info) == FrameSource::ReadResult::kFrame) ++frames;
  EXPECT_EQ(frames, 5);
  EXPECT_EQ(info.t_capture_ns, 99'040'000'000);  // the last frame's info is left in place
}

TEST(MhaFrameSource, RejectNames) {
  EXPECT_STREQ(frame_reject_name(FrameReject::kNone), "none");
  EXPECT_STREQ(frame_reject_name(FrameReject::kBadSize), "bad_size");
  EXPECT_STREQ(frame_reject_name(FrameReject::kBadType), "bad_type");
  EXPECT_STREQ(frame_reject_name(FrameReject::kCorrupt), "corrupt");
  EXPECT_STREQ(frame_reject_name(FrameReject::kBadTimestamp), "bad_timestamp");
}

TEST(MhaFrameSource, MissingFileThrowsNamingIt) {
  try {
    MhaFrameSource src("/nonexistent/x.mha");
    FAIL() << "opened";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent/x.mha"), std::string::npos);
  }
}

TEST_F(MhaSourcesTemp, InvalidImageStatusIsRejectedAndPlaybackGoesOn) {
  const std::string us = replace(slurp(kUltrasonix), "Seq_Frame0001_ImageStatus = OK",
                                 "Seq_Frame0001_ImageStatus = INVALID");
  MhaFrameSource src(write("status.mha", us));
  std::vector<std::uint8_t> buf(820 * 616);
  std::vector<FrameSource::ReadResult> got;
  FrameInfo info;
  for (FrameSource::ReadResult r;
       (r = src.read(buf.data(), &info)) != FrameSource::ReadResult::kEnd;) {
    got.push_back(r);
    if (r == FrameSource::ReadResult::kRejected) {
      EXPECT_EQ(info.reject, FrameReject::kCorrupt);
      EXPECT_EQ(info.source_index, 1u);
    }
  }
  using R = FrameSource::ReadResult;
  EXPECT_EQ(got, (std::vector<R>{R::kFrame, R::kRejected, R::kFrame, R::kFrame, R::kFrame}));
}

TEST_F(MhaSourcesTemp, CorruptDataGivesOneRejectionThenEnd) {
  const std::string nw = slurp(kNwire);
  const auto split = nw.find("ElementDataFile = LOCAL\n") + 24;
  std::string damaged = nw;
  for (std::size_t i = split + 250000; i < split + 250100; ++i) damaged[i] = '\x5a';
  std::string cut = nw.substr(0, split + 100000);
  cut = replace(cut, "CompressedDataSize = 547799", "CompressedDataSize = 100000");
  for (const std::string& bytes : {damaged, cut}) {
    MhaFrameSource src(write("bad.mha", bytes));
    std::vector<std::uint8_t> buf(820 * 616);
    int frames = 0, rejected = 0, calls = 0;
    FrameInfo info;
    for (;;) {
      ASSERT_LT(++calls, 200);
      const auto r = src.read(buf.data(), &info);
      if (r == FrameSource::ReadResult::kEnd) break;
      if (r == FrameSource::ReadResult::kFrame) {
        EXPECT_EQ(rejected, 0) << "a frame after the rejection";
        ++frames;
      } else {
        ASSERT_EQ(r, FrameSource::ReadResult::kRejected);
        EXPECT_EQ(info.reject, FrameReject::kCorrupt);
        ++rejected;
      }
    }
    EXPECT_EQ(rejected, 1);
    EXPECT_LT(frames, 97);
    EXPECT_STRNE(src.data_error(), "");
    EXPECT_EQ(src.read(buf.data(), &info), FrameSource::ReadResult::kEnd);
  }
}

// Seq_Frame0000 of NwirePhantomFreehand.igs.mha, copied from the header.
const double kProbe0[16] = {0.956683,   -0.263308, 0.124204,  -190.886,  0.269031, 0.962616,
                            -0.0315089, -98.0911,  -0.111264, 0.0635588, 0.991756, -1949.07,
                            0,          0,         0,         1};
const double kRef0[16] = {0.260287,   0.964665, 0.0408926,  -208.632,   -0.96117, 0.262899,
                          -0.0838866, -115.511, -0.0916731, -0.0174702, 0.995636, -1992.7,
                          0,          0,        0,          1};

TEST(MhaPoseSource, ProbeToReferenceInMetres) {
  MhaPoseSource src(kNwire);
  EXPECT_STREQ(src.name(), "mha");
  ASSERT_EQ(src.pose_count(), 97u);
  ASSERT_EQ(src.first_timestamp_ns(), std::optional<TimeNs>(345'627'957'000));
  src.set_time_shift(-345'627'957'000);
  PoseSample p;
  PoseReject why = PoseReject::kNone;
  std::uint64_t where = 0;
  ASSERT_EQ(src.read(&p, &why, &where), PoseSource::ReadResult::kPose);
  EXPECT_EQ(p.t_sample_ns, 0);
  EXPECT_EQ(p.seq, 0u);

  // Independent: the plain 4x4 algebra on the header numbers (no re-orthonormalisation).
  const Eigen::Matrix4d expect = row_major(kRef0).inverse() * row_major(kProbe0);
  for (int k = 0; k < 3; ++k) EXPECT_NEAR(p.position_m[k], expect(k, 3) * 1e-3, 1e-6) << k;
  const Eigen::Quaterniond q(p.orientation_xyzw[3], p.orientation_xyzw[0], p.orientation_xyzw[1],
                             p.orientation_xyzw[2]);
  EXPECT_NEAR(q.norm(), 1.0, 1e-12);
  EXPECT_GE(q.w(), 0.0);
  EXPECT_LT((q.toRotationMatrix() - expect.topLeftCorner<3, 3>()).cwiseAbs().maxCoeff(), 1e-3);

  int poses = 1;
  TimeNs last = p.t_sample_ns;
  while (src.read(&p, &why, &where) == PoseSource::ReadResult::kPose) {
    EXPECT_GT(p.t_sample_ns, last);
    last = p.t_sample_ns;
    ++poses;
  }
  EXPECT_EQ(poses, 97);
  EXPECT_EQ(last, 355'783'014'000 - 345'627'957'000);
  EXPECT_EQ(src.read(&p, &why, &where), PoseSource::ReadResult::kEnd);
}

TEST(MhaPoseSource, EmptyReferenceUsesToolAsIs) {
  MhaPoseSource src(kNwire, MhaPoseOptions{"ProbeToTracker", "", 0.05});
  PoseSample p;
  PoseReject why;
  ASSERT_EQ(src.read(&p, &why, nullptr), PoseSource::ReadResult::kPose);
  EXPECT_NEAR(p.position_m[0], -0.190886, 1e-12);
  EXPECT_NEAR(p.position_m[1], -0.0980911, 1e-12);
  EXPECT_NEAR(p.position_m[2], -1.94907, 1e-12);
  const Eigen::Quaterniond q(p.orientation_xyzw[3], p.orientation_xyzw[0], p.orientation_xyzw[1],
                             p.orientation_xyzw[2]);
  EXPECT_LT((q.toRotationMatrix() - row_major(kProbe0).topLeftCorner<3, 3>()).cwiseAbs().maxCoeff(),
            1e-4);
}

TEST(MhaPoseSource, InvalidStatusIsRejected) {
  // The stylus is INVALID in every frame of this recording.
  MhaPoseSource src(kNwire, MhaPoseOptions{"StylusToTracker", "", 0.05});
  EXPECT_EQ(src.rejected_count(PoseReject::kInvalid), 97u);
  PoseSample p;
  PoseReject why = PoseReject::kNone;
  std::uint64_t where = 99;
  ASSERT_EQ(src.read(&p, &why, &where), PoseSource::ReadResult::kRejected);
  EXPECT_EQ(why, PoseReject::kInvalid);
  EXPECT_EQ(where, 0u);
}

TEST(MhaPoseSource, UnknownTransformNamesThrow) {
  try {
    MhaPoseSource src(kUltrasonix);
    FAIL() << "no tracking data, but it opened";
  } catch (const std::runtime_error& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("no frame has a ProbeToTrackerTransform"), std::string::npos) << m;
    EXPECT_NE(m.find("transforms in the file: none"), std::string::npos) << m;
  }
  try {
    MhaPoseSource src(kNwire, MhaPoseOptions{"ProbeToTracker", "TableToTracker", 0.05});
    FAIL() << "opened";
  } catch (const std::runtime_error& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("TableToTrackerTransform"), std::string::npos) << m;
    EXPECT_NE(m.find("ProbeToTracker, ReferenceToTracker, StylusToTracker"), std::string::npos)
        << m;
  }
}

TEST_F(MhaSourcesTemp, DamagedTransformsAreCountedPerFrame) {
  std::string nw = slurp(kNwire);
  nw = replace(nw, "Seq_Frame0003_ProbeToTrackerTransform = 0.955505",
               "Seq_Frame0003_ProbeToTrackerTransform = abc");
  nw = drop_line(nw, "Seq_Frame0004_ProbeToTrackerTransform =");
  nw = replace(nw, "Seq_Frame0004_ProbeToTrackerTransformStatus",
               "Seq_Frame0004_ProbeToTrackerTransform = 1 0 0 0 0 nan 0 0 0 0 1 0 0 0 0 1\n"
               "Seq_Frame0004_ProbeToTrackerTransformStatus");
  nw = replace(nw, "Seq_Frame0006_ProbeToTrackerTransformStatus = OK",
               "Seq_Frame0006_ProbeToTrackerTransformStatus = INVALID");
  nw = drop_line(nw, "Seq_Frame0007_ProbeToTrackerTransform =");
  nw = drop_line(nw, "Seq_Frame0009_ProbeToTrackerTransform =");
  nw = replace(nw, "Seq_Frame0009_ProbeToTrackerTransformStatus",  // a scale, not a rotation
               "Seq_Frame0009_ProbeToTrackerTransform = 2 0 0 1 0 2 0 2 0 0 2 3 0 0 0 1\n"
               "Seq_Frame0009_ProbeToTrackerTransformStatus");
  nw = drop_line(nw, "Seq_Frame0011_ProbeToTrackerTransform =");
  nw = replace(nw, "Seq_Frame0011_ProbeToTrackerTransformStatus",  // a mirror
               "Seq_Frame0011_ProbeToTrackerTransform = -1 0 0 1 0 1 0 2 0 0 1 3 0 0 0 1\n"
               "Seq_Frame0011_ProbeToTrackerTransformStatus");
  nw = replace(nw, "Seq_Frame0010_ReferenceToTrackerTransformStatus = OK",
               "Seq_Frame0010_ReferenceToTrackerTransformStatus = MISSING");
  nw = replace(nw, "Seq_Frame0012_ReferenceToTrackerTransform = ",
               "Seq_Frame0012_ReferenceToTrackerTransform = 1 2 3 ");

  MhaPoseSource src(write("damaged.mha", nw));
  std::vector<std::pair<std::uint64_t, PoseReject>> rejected;
  PoseSample p;
  PoseReject why;
  std::uint64_t where;
  int poses = 0;
  for (PoseSource::ReadResult r;
       (r = src.read(&p, &why, &where)) != PoseSource::ReadResult::kEnd;) {
    if (r == PoseSource::ReadResult::kRejected)
      rejected.emplace_back(where, why);
    else
      ++poses;
  }
  using P = PoseReject;
  const std::vector<std::pair<std::uint64_t, PoseReject>> expect = {
      {3, P::kMalformed}, {4, P::kNonFinite}, {6, P::kInvalid},    {7, P::kMalformed},
      {9, P::kMalformed}, {10, P::kInvalid},  {11, P::kMalformed}, {12, P::kMalformed}};
  EXPECT_EQ(rejected, expect);
  EXPECT_EQ(poses, 97 - 8);
}

TEST(MhaPoseSource, NearestRotation) {
  const Eigen::Matrix3d r0 =
      Eigen::AngleAxisd(0.7, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix();
  Eigen::Matrix3d noisy = r0;
  noisy(0, 1) += 2e-4;
  noisy(2, 0) -= 1e-4;
  Eigen::Matrix3d r;
  ASSERT_TRUE(mha_nearest_rotation(noisy, 0.05, &r));
  EXPECT_LT((r * r.transpose() - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_NEAR(r.determinant(), 1.0, 1e-12);
  EXPECT_LT((r - r0).cwiseAbs().maxCoeff(), 3e-4);
  EXPECT_FALSE(mha_nearest_rotation(1.2 * r0, 0.05, &r));
  EXPECT_FALSE(mha_nearest_rotation(-r0, 0.05, &r));  // det -1
  Eigen::Matrix3d nan = r0;
  nan(1, 1) = std::nan("");
  EXPECT_FALSE(mha_nearest_rotation(nan, 0.05, &r));
}

TEST(MhaPoseSource, RejectNames) {
  EXPECT_STREQ(pose_reject_name(PoseReject::kNone), "none");
  EXPECT_STREQ(pose_reject_name(PoseReject::kMalformed), "malformed");
  EXPECT_STREQ(pose_reject_name(PoseReject::kInvalid), "invalid");
  EXPECT_STREQ(pose_reject_name(PoseReject::kNonFinite), "non_finite");
  EXPECT_STREQ(pose_reject_name(PoseReject::kBadQuaternion), "bad_quaternion");
  EXPECT_STREQ(pose_reject_name(PoseReject::kOutOfOrder), "out_of_order");
  EXPECT_STREQ(pose_reject_name(PoseReject::kDuplicate), "duplicate");
}

}  // namespace
}  // namespace echosight
