// PLUS's two-file form (a video buffer and a tracker buffer, as PLUS's TemporalCalibration reads
// them; docs/file-formats.md). ../shared/data/plus/ holds no pair recorded by PLUS, so the real
// N-wire recording is written out in that form (echosight-mha-split, pipeline/tools/mha_split.h)
// and the two-file run must give what the one-file run gives: the same cloud voxel by voxel,
// the same temporal-calibration answer. A tracker at twice the frame rate with INVALID samples
// between the frames must too (the frames' own poses are all still there); one at half the
// rate still reconstructs every frame. Broken pairs fail with one message naming the file.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <string>

#include "pipeline/apps/source_factory.h"
#include "pipeline/eval/temporal_signals.h"
#include "pipeline/sources/mha_pair.h"
#include "pipeline/sources/mha_pose_source.h"
#include "pipeline/sources/mha_sequence.h"
#include "pipeline/tools/mha_split.h"
#include "tests/unit/daemon_run.h"
#include "tests/unit/example_config.h"
#include "tests/unit/plus_test_data.h"

using namespace echosight;
using echosight::test::kNwire;

namespace {

std::string two_file_tmp() {
  const auto d = std::filesystem::temp_directory_path() / "es_two_file_test";
  std::filesystem::create_directories(d);
  return d.string() + "/";
}

struct SplitPair {
  std::string video, tracker;
  MhaSplitResult split;
};

SplitPair split_nwire(const std::string& tag, const MhaSplitOptions& o = {}) {
  SplitPair p{two_file_tmp() + tag + "_video.mha", two_file_tmp() + tag + "_tracker.mha", {}};
  p.split = split_mha_recording(kNwire, p.video, p.tracker, o);
  return p;
}

std::string two_file_write(const std::string& name, const std::string& text) {
  const std::string path = two_file_tmp() + name;
  std::ofstream(path, std::ios::binary) << text;
  return path;
}

// Adds `shift` seconds to every Seq_FrameNNNN_Timestamp of a header-only file.
std::string two_file_shift_times(const std::string& text, double shift) {
  std::istringstream in(text);
  std::ostringstream out;
  std::string line;
  out.precision(12);
  while (std::getline(in, line)) {
    const auto p = line.find("_Timestamp = ");
    if (p != std::string::npos)
      line = line.substr(0, p + 13) + std::to_string(std::stod(line.substr(p + 13)) + shift);
    out << line << '\n';
  }
  return out.str();
}

Config two_file_nwire_config() {
  ConfigResult r = load_config(example_with_data_dir("plus-nwire.toml"));
  for (const auto& e : r.errors) ADD_FAILURE() << e;
  r.config.frames.path = kNwire;
  r.config.poses.path = kNwire;
  return r.config;
}

Config two_file_pair_config(const SplitPair& p) {
  Config c = two_file_nwire_config();
  c.frames.path = p.video;
  c.poses.path = p.tracker;
  return c;
}

template <class F>
std::string two_file_error(F&& f) {
  try {
    f();
  } catch (const std::exception& e) {
    return e.what();
  }
  return "(no error)";
}

}  // namespace

TEST(MhaTwoFile, ATrackerBufferOpensWithoutImages) {
  const std::string body =
      "Seq_Frame0000_ProbeToTrackerTransform = 1 0 0 0 0 1 0 0 0 0 1 0 0 0 0 1\n"
      "Seq_Frame0000_Timestamp = 1.0\n"
      "Seq_Frame0001_ProbeToTrackerTransform = 1 0 0 2 0 1 0 0 0 0 1 0 0 0 0 1\n"
      "Seq_Frame0001_ProbeToTrackerTransformStatus = INVALID\n"
      "Seq_Frame0001_Timestamp = 1.5\n"
      "Seq_Frame0002_ProbeToTrackerTransform = 1 0 0 4 0 1 0 0 0 0 1 0 0 0 0 1\n"
      "Seq_Frame0002_Timestamp = 2.0\n";
  // As PLUS writes it (ElementType MET_OTHER for a buffer that never had images), and without
  // a newline after the last line.
  const MhaSequence a(two_file_write(
      "t3.mha", "ObjectType = Image\nNDims = 3\nDimSize = 0 0 3\nElementType = MET_OTHER\n" + body +
                    "ElementDataFile = LOCAL"));
  EXPECT_FALSE(a.has_images());
  EXPECT_EQ(a.frame_count(), 3u);
  EXPECT_EQ(a.frame_bytes(), 0u);
  EXPECT_DOUBLE_EQ(a.timestamp(2), 2.0);
  EXPECT_EQ(a.transform_lookup(1, "ProbeToTracker").state, MhaTransform::State::kInvalid);
  MhaPoseOptions o;
  o.reference = "";
  const MhaPoseSource poses(a, o);
  EXPECT_EQ(poses.pose_count(), 3u);
  EXPECT_EQ(poses.rejected_count(PoseReject::kInvalid), 1u) << "INVALID is skipped and counted";
  // No frame count in DimSize (NDims 2, or 0): the fields give it.
  for (const char* dims : {"NDims = 2\nDimSize = 0 0\n", "NDims = 3\nDimSize = 0 0 0\n"}) {
    const MhaSequence b(two_file_write("tn.mha", std::string("ObjectType = Image\n") + dims +
                                                     "ElementType = MET_UCHAR\n" + body +
                                                     "ElementDataFile = LOCAL\n"));
    EXPECT_EQ(b.frame_count(), 3u) << dims;
  }
  // A gap in the fields: the frame without a timestamp is named.
  const std::string gap = test::drop_line(body, "Seq_Frame0001_Timestamp");
  const std::string e = two_file_error([&] {
    MhaSequence(two_file_write("tg.mha", "NDims = 2\nDimSize = 0 0\nElementType = MET_UCHAR\n" +
                                             gap + "ElementDataFile = LOCAL\n"));
  });
  EXPECT_NE(e.find("tg.mha"), std::string::npos) << e;
  EXPECT_NE(e.find("Seq_Frame0001_Timestamp"), std::string::npos) << e;
  // No fields at all.
  EXPECT_NE(two_file_error([&] {
              MhaSequence(
                  two_file_write("te.mha", "NDims = 2\nDimSize = 0 0\nElementDataFile = LOCAL\n"));
            }).find("empty tracker buffer"),
            std::string::npos);
  // One side zero is still a broken DimSize, not a tracker buffer.
  EXPECT_NE(two_file_error([&] {
              MhaSequence(two_file_write("t1.mha",
                                         "NDims = 3\nDimSize = 0 5 3\nElementType = "
                                         "MET_UCHAR\n" +
                                             body + "ElementDataFile = LOCAL\n"));
            }).find("width and height"),
            std::string::npos);
}

TEST(MhaTwoFile, TheSplitRecordingIsPlusTwoFileForm) {
  const SplitPair p = split_nwire("same");
  const MhaSequence one(kNwire), video(p.video), tracker(p.tracker);
  EXPECT_TRUE(video.has_images());
  EXPECT_EQ(video.frame_count(), 97u);
  EXPECT_TRUE(video.transform_names().empty()) << "a video buffer has no transforms";
  EXPECT_EQ(video.image_orientation(), "MFA");
  EXPECT_FALSE(tracker.has_images());
  EXPECT_EQ(tracker.frame_count(), 97u);
  EXPECT_EQ(tracker.transform_names(), one.transform_names());
  for (std::size_t i = 0; i < 97; ++i) {
    EXPECT_EQ(video.timestamp(i), one.timestamp(i));
    EXPECT_EQ(tracker.timestamp(i), one.timestamp(i));
  }
  const MhaPairSummary s = check_mha_pair(video, tracker, MhaPoseOptions{});
  std::printf("[ two-file ] %s\n", describe_mha_pair(s).c_str());
  EXPECT_EQ(s.video_frames, 97u);
  EXPECT_GT(s.overlap_s, 7.0);
}

TEST(MhaTwoFile, TheTwoFileRunGivesTheOneFileCloud) {
  const test::RunOut one = test::run_once(two_file_nwire_config(), false);
  ASSERT_EQ(one.totals.used, 97u);
  ASSERT_GT(one.voxels.size(), 300u);

  // Same rate; then twice the frame rate with three INVALID samples between frames.
  const SplitPair same = split_nwire("same");
  MhaSplitOptions o;
  o.tracker_upsample = 2;
  o.invalid = {1, 41, 99};  // odd: interpolated samples, not a frame's own pose
  const SplitPair fast = split_nwire("fast", o);
  EXPECT_EQ(fast.split.tracker_samples, 193u);
  EXPECT_EQ(fast.split.marked_invalid, 3u);
  EXPECT_EQ(MhaPoseSource(fast.tracker).rejected_count(PoseReject::kInvalid), 3u);
  for (const SplitPair* p : {&same, &fast}) {
    const test::RunOut two = test::run_once(two_file_pair_config(*p), false);
    const test::CloudDiff d = test::compare_clouds(one, two);
    std::printf(
        "[ two-file ] %s: %zu voxels (one-file %zu), %zu missing, %zu recounted, "
        "worst %.3g m\n",
        p->tracker.c_str(), two.voxels.size(), one.voxels.size(), d.missing, d.recounted,
        d.worst_m);
    EXPECT_EQ(two.totals.used, 97u);
    EXPECT_EQ(two.voxels.size(), one.voxels.size());
    EXPECT_EQ(d.missing, 0u);
    EXPECT_EQ(d.recounted, 0u);
    EXPECT_LT(d.worst_m, 1e-6);
  }

  // Half the frame rate: every other pose gone, the rest interpolated to the frame times.
  MhaSplitOptions h;
  h.tracker_stride = 2;
  const SplitPair slow = split_nwire("slow", h);
  EXPECT_EQ(slow.split.tracker_samples, 49u);
  const test::RunOut two = test::run_once(two_file_pair_config(slow), false);
  const test::CloudDiff d = test::compare_clouds(one, two);
  std::printf(
      "[ two-file ] half-rate tracker: %llu frames used, %zu voxels, %zu not in the "
      "one-file cloud\n",
      static_cast<unsigned long long>(two.totals.used), two.voxels.size(), d.missing);
  EXPECT_EQ(two.totals.used, 97u) << "every frame lies between two tracker samples";
  EXPECT_GT(two.voxels.size(), one.voxels.size() / 2);
}

TEST(MhaTwoFile, TemporalCalibrationGivesTheOneFileAnswer) {
  const FanGeometry fan = linear_fan_for(820, 616);
  const MhaPoseOptions po;
  const TemporalCalibResult one = estimate_time_offset(temporal_signals_from_mha(kNwire, fan, po));
  const SplitPair same = split_nwire("same");
  const TemporalSignals s = temporal_signals_from_mha_pair(same.video, same.tracker, fan, po);
  EXPECT_EQ(s.pose_t_s.size(), 97u);
  const TemporalCalibResult two = estimate_time_offset(s);
  std::printf("[ two-file ] temporal calib: one-file %.5f s (%s), two-file %.5f s (%s)\n",
              one.offset_s, one.reliable ? "reliable" : one.why.c_str(), two.offset_s,
              two.reliable ? "reliable" : two.why.c_str());
  EXPECT_EQ(two.reliable, one.reliable);
  EXPECT_EQ(two.why, one.why);
  EXPECT_EQ(two.offset_s, one.offset_s);
  EXPECT_FALSE(two.reliable) << "an N-wire scan is no flat-bottom sweep: refused as before";

  MhaSplitOptions o;
  o.tracker_upsample = 2;
  o.invalid = {1, 41, 99};
  const SplitPair fast = split_nwire("fast", o);
  const TemporalSignals f = temporal_signals_from_mha_pair(fast.video, fast.tracker, fan, po);
  EXPECT_EQ(f.pose_t_s.size(), 193u - 3u) << "INVALID samples left out";
  const TemporalCalibResult r = estimate_time_offset(f);
  std::printf("[ two-file ] twice-rate tracker: %.5f s (%s)\n", r.offset_s,
              r.reliable ? "reliable" : r.why.c_str());
  EXPECT_EQ(r.reliable, one.reliable);
}

TEST(MhaTwoFile, BrokenPairsAreClearErrors) {
  const SplitPair p = split_nwire("same");
  const std::string tracker_text = test::slurp(p.tracker);
  MhaPoseOptions po;
  const FanGeometry fan = linear_fan_for(820, 616);
  auto expect_all = [](const std::string& e, std::initializer_list<const char*> parts) {
    for (const char* part : parts) EXPECT_NE(e.find(part), std::string::npos) << e;
  };
  // A tracker sample without its timestamp.
  const std::string no_ts =
      two_file_write("no_ts_tracker.mha", test::drop_line(tracker_text, "Seq_Frame0005_Timestamp"));
  Config c = two_file_pair_config(p);
  c.poses.path = no_ts;
  expect_all(two_file_error([&] { make_sources(c); }),
             {"no_ts_tracker.mha", "Seq_Frame0005_Timestamp", "missing"});
  // The tracker without the named transform.
  c = two_file_pair_config(p);
  c.poses.mha_tool = "NeedleToTracker";
  expect_all(two_file_error([&] { make_sources(c); }),
             {"same_tracker.mha", "NeedleToTrackerTransform", "ProbeToTracker"});
  // The pair swapped: the video buffer has no images.
  c = two_file_pair_config(p);
  std::swap(c.frames.path, c.poses.path);
  expect_all(two_file_error([&] { make_sources(c); }),
             {"same_tracker.mha", "no images", "swapped"});
  expect_all(two_file_error([&] { temporal_signals_from_mha_pair(p.tracker, p.video, fan, po); }),
             {"same_tracker.mha", "no images"});
  // A video buffer with no transform is not a one-file recording either.
  c = two_file_pair_config(p);
  c.poses.path = p.video;
  c.frames.path = kNwire;
  expect_all(two_file_error([&] { make_sources(c); }), {"same_video.mha", "no frame has a"});
  // Time ranges that do not overlap: another recording's tracker buffer.
  const std::string later =
      two_file_write("later_tracker.mha", two_file_shift_times(tracker_text, 1000));
  c = two_file_pair_config(p);
  c.poses.path = later;
  expect_all(two_file_error([&] { make_sources(c); }),
             {"same_video.mha", "later_tracker.mha", "do not overlap", "345.62"});
  expect_all(two_file_error([&] { temporal_signals_from_mha_pair(p.video, later, fan, po); }),
             {"do not overlap"});
  // Every tool sample INVALID.
  std::string all_invalid = tracker_text;
  for (std::size_t q = 0;
       (q = all_invalid.find("ProbeToTrackerTransformStatus = OK", q)) != std::string::npos;)
    all_invalid.replace(q + 32, 2, "INVALID");
  c = two_file_pair_config(p);
  c.poses.path = two_file_write("invalid_tracker.mha", all_invalid);
  expect_all(two_file_error([&] { make_sources(c); }), {"invalid_tracker.mha", "no frame where"});
}
