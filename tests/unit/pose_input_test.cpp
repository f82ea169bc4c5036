// Pose inputs: the CSV line parser and the checks the pose reader applies to every source.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <limits>

#include "pipeline/sources/csv_pose_source.h"
#include "pipeline/stages/pose_reader_stage.h"

using namespace echosight;

TEST(CsvPoseSource, ParsesAWellFormedLine) {
  PoseSample p;
  ASSERT_TRUE(CsvPoseSource::parse_line("123456789,0.1,-0.2,0.3,0,0,0.7071068,0.7071068\n", &p));
  EXPECT_EQ(p.t_sample_ns, 123456789);
  EXPECT_DOUBLE_EQ(p.position_m[1], -0.2);
  EXPECT_DOUBLE_EQ(p.orientation_xyzw[3], 0.7071068);
}

TEST(CsvPoseSource, RejectsMalformedLines) {
  PoseSample p;
  for (const char* bad : {"", "abc", "1,2,3", "1,0,0,0,0,0,0", "1,0,0,0,0,0,0,1,9",
                          "1,0,0,0,0,0,0,x", "1.5,0,0,0,0,0,0,1", "1;0;0;0;0;0;0;1",
                          "99999999999999999999999,0,0,0,0,0,0,1", "1,0,0,0,0,0,0,1 trailing"}) {
    EXPECT_FALSE(CsvPoseSource::parse_line(bad, &p)) << "accepted: \"" << bad << "\"";
  }
}

TEST(CsvPoseSource, CountsBadLinesWithTheirLineNumberAndKeepsReading) {
  const auto path = std::filesystem::temp_directory_path() / "echosight_poses_test.csv";
  {
    std::ofstream f(path);
    f << "t_ns,x,y,z,qx,qy,qz,qw\n"
      << "1000,0,0,0,0,0,0,1\n"
      << "garbage line\n"
      << "# a comment\n"
      << "2000,0.001,0,0,0,0,0,1\n"
      << std::string(2000, '7') << "\n"  // overlong
      << "3000,0.002,0,0,0,0,0,1\n";
  }
  CsvPoseSource s(path.string());
  ASSERT_TRUE(s.first_timestamp_ns().has_value());
  EXPECT_EQ(*s.first_timestamp_ns(), 1000);
  PoseSample p;
  PoseReject why;
  std::uint64_t where = 0;
  int poses = 0, rejected = 0;
  std::uint64_t first_bad_line = 0;
  for (;;) {
    const auto r = s.read(&p, &why, &where);
    if (r == PoseSource::ReadResult::kEnd) break;
    if (r == PoseSource::ReadResult::kPose) ++poses;
    if (r == PoseSource::ReadResult::kRejected) {
      EXPECT_EQ(why, PoseReject::kMalformed);
      if (!first_bad_line) first_bad_line = where;
      ++rejected;
    }
  }
  EXPECT_EQ(poses, 3);
  EXPECT_EQ(rejected, 2);
  EXPECT_EQ(first_bad_line, 3u) << "line numbers count from 1, header included";
  std::filesystem::remove(path);
}

TEST(CsvPoseSource, MissingFileThrowsWithThePath) {
  try {
    CsvPoseSource s("/nonexistent/poses.csv");
    FAIL();
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent/poses.csv"), std::string::npos);
  }
}

TEST(PoseValidation, RejectsNonFiniteBadQuaternionOutOfOrderAndDuplicate) {
  PoseSample p;
  p.t_sample_ns = 100;
  EXPECT_EQ(PoseReaderStage::validate(p, 50), PoseReject::kNone);
  EXPECT_EQ(PoseReaderStage::validate(p, 100), PoseReject::kDuplicate);
  EXPECT_EQ(PoseReaderStage::validate(p, 150), PoseReject::kOutOfOrder);
  PoseSample n = p;
  n.position_m[1] = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(PoseReaderStage::validate(n, 50), PoseReject::kNonFinite);
  PoseSample inf = p;
  inf.orientation_xyzw[0] = std::numeric_limits<double>::infinity();
  EXPECT_EQ(PoseReaderStage::validate(inf, 50), PoseReject::kNonFinite);
  PoseSample q = p;
  q.orientation_xyzw[3] = 2.0;
  EXPECT_EQ(PoseReaderStage::validate(q, 50), PoseReject::kBadQuaternion);
}
