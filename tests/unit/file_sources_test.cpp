// The image-folder + pose-CSV sources and the OpenCV video source, on frames the simulator drew:
// a scan exported to files and replayed must give exactly the cloud of the direct run, and every
// broken entry must be counted under its reason while the rest plays.
#include <gtest/gtest.h>

#include <cinttypes>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>

#include "pipeline/apps/source_factory.h"
#include "pipeline/config/config.h"
#include "pipeline/graph/pipeline.h"
#include "pipeline/imageio/opencv_io.h"
#include "pipeline/sim/sim_sources.h"
#include "pipeline/sources/image_folder_source.h"
#include "pipeline/sources/video_capture_source.h"

namespace fs = std::filesystem;
using namespace echosight;

namespace {

SimConfig short_scan() {
  SimConfig s = quick_sim_config();
  // Half that under the sanitizers, where the simulator renders about 8x slower.
  s.trajectory.pass_length_scale = ECHOSIGHT_SANITIZER_RUN ? 0.2 : 0.4;
  s.trajectory.tilt_angles_deg.clear();
  return s;
}

std::vector<Voxel> run_pipeline(const Config& cfg, Pipeline::FrameTotals* totals,
                                std::string* summary) {
  Sources src = make_sources(cfg);
  Pipeline p(cfg, std::move(src.frames), std::move(src.poses), false, false);
  p.start();
  p.join();
  *totals = p.frame_totals();
  if (summary) *summary = p.summary_json(0, "");
  std::vector<Voxel> v(p.hash().size());
  p.hash().copy_to(v.data());
  return v;
}

// Writes the simulated scan as frames.csv + PNGs + poses.csv; returns the frame count.
int export_scan(const Config& cfg, const fs::path& dir) {
  fs::remove_all(dir);
  fs::create_directories(dir);
  Sources src = make_sources(cfg);
  const int w = cfg.fan.image_width, h = cfg.fan.image_height;
  cv::Mat img(h, w, CV_8UC1);
  std::ofstream frames(dir / "frames.csv");
  frames << "index,t_ns,file\n";
  FrameInfo info;
  int n = 0;
  while (src.frames->read(img.data, &info) == FrameSource::ReadResult::kFrame) {
    char name[32];
    std::snprintf(name, sizeof name, "f%05d.png", n);
    imageio::imwrite((dir / name).string(), img);
    frames << info.source_index << "," << info.t_capture_ns << "," << name << "\n";
    ++n;
  }
  std::ofstream poses(dir / "poses.csv");
  poses << "t_ns,x,y,z,qx,qy,qz,qw\n";
  PoseSample p;
  PoseReject why;
  std::uint64_t where;
  while (src.poses->read(&p, &why, &where) == PoseSource::ReadResult::kPose) {
    char line[256];
    std::snprintf(line, sizeof line, "%" PRId64 ",%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g\n",
                  p.t_sample_ns, p.position_m[0], p.position_m[1], p.position_m[2],
                  p.orientation_xyzw[0], p.orientation_xyzw[1], p.orientation_xyzw[2],
                  p.orientation_xyzw[3]);
    poses << line;
  }
  return n;
}

}  // namespace

TEST(FileSources, FolderAndPoseCsvReplayGiveTheDirectRunsCloud) {
  Config sim = load_config("").config;
  sim.sim = short_scan();
  Pipeline::FrameTotals direct_totals;
  const std::vector<Voxel> direct = run_pipeline(sim, &direct_totals, nullptr);

  const fs::path dir = fs::temp_directory_path() / "es_folder_scan";
  const int n = export_scan(sim, dir);
  ASSERT_GT(n, 50);
  Config rep = sim;
  rep.frames.source = "folder";
  rep.frames.path = dir.string();
  rep.poses.source = "csv";
  rep.poses.path = (dir / "poses.csv").string();
  Pipeline::FrameTotals totals;
  const std::vector<Voxel> replay = run_pipeline(rep, &totals, nullptr);
  EXPECT_EQ(totals.used, direct_totals.used);
  ASSERT_EQ(replay.size(), direct.size());
  double worst = 0;
  for (std::size_t i = 0; i < direct.size(); ++i)
    for (int a = 0; a < 3; ++a)
      worst =
          std::max(worst, static_cast<double>(std::fabs(direct[i].mean[a] - replay[i].mean[a])));
  EXPECT_LT(worst, 1e-4) << "replayed cloud differs from the direct run by more than 0.1 mm";
}

TEST(FileSources, BrokenFolderEntriesAreCountedByReasonAndTheRestPlays) {
  Config sim = load_config("").config;
  sim.sim = short_scan();
  const fs::path dir = fs::temp_directory_path() / "es_folder_broken";
  const int n = export_scan(sim, dir);
  // Append broken entries after the last good frame (later timestamps, so only their own fault
  // can reject them).
  const std::int64_t t_last = static_cast<std::int64_t>((n + 1) * 1e9 / sim.sim.fps);
  imageio::imwrite((dir / "small.png").string(), cv::Mat(100, 100, CV_8UC1, cv::Scalar(7)));
  imageio::imwrite((dir / "deep.png").string(),
                   cv::Mat(sim.fan.image_height, sim.fan.image_width, CV_16UC1, cv::Scalar(7)));
  std::ofstream(dir / "garbage.png") << "not an image";
  {
    std::ofstream f(dir / "frames.csv", std::ios::app);
    f << "9001," << t_last << ",small.png\n"
      << "9002," << t_last + 1000 << ",deep.png\n"
      << "9003," << t_last + 2000 << ",garbage.png\n"
      << "9004," << t_last + 3000 << ",missing.png\n"
      << "this line is not a frame\n"
      << "9005," << t_last - 5'000'000'000LL << ",f00000.png\n";  // goes back in time
  }
  Config rep = sim;
  rep.frames.source = "folder";
  rep.frames.path = dir.string();
  rep.poses.source = "csv";
  rep.poses.path = (dir / "poses.csv").string();
  Pipeline::FrameTotals totals;
  std::string js;
  run_pipeline(rep, &totals, &js);
  EXPECT_EQ(totals.in, static_cast<std::uint64_t>(n + 6));
  EXPECT_EQ(totals.in, totals.used + totals.dropped);
  EXPECT_NE(js.find("\"bad_size\": 1"), std::string::npos) << js;
  EXPECT_NE(js.find("\"bad_type\": 1"), std::string::npos) << js;
  EXPECT_NE(js.find("\"corrupt\": 3"), std::string::npos) << js;
  EXPECT_NE(js.find("\"bad_timestamp\": 1"), std::string::npos) << js;
}

TEST(FileSources, FolderWithoutFramesCsvIsAClearError) {
  const fs::path dir = fs::temp_directory_path() / "es_folder_empty";
  fs::create_directories(dir);
  fs::remove(dir / "frames.csv");
  try {
    ImageFolderSource s(dir.string(), 0, 0);
    FAIL();
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("frames.csv"), std::string::npos) << e.what();
  }
}

TEST(FileSources, VideoFileFramesAreReadWithTimestampsAndWrongSizeIsRejected) {
  const fs::path path = fs::temp_directory_path() / "es_video.avi";
  const int w = 160, h = 120;
  {
    imageio::VideoWriter vw(path.string(), imageio::fourcc('M', 'J', 'P', 'G'), 25.0,
                            cv::Size(w, h), false);
    ASSERT_TRUE(vw.isOpened()) << "OpenCV cannot write MJPG AVI here";
    for (int k = 0; k < 20; ++k) vw.write(cv::Mat(h, w, CV_8UC1, cv::Scalar(10 * k)));
  }
  VideoCaptureSource src(path.string(), w, h);
  EXPECT_FALSE(src.is_live());
  std::vector<std::uint8_t> buf(w * h);
  FrameInfo info;
  int frames = 0;
  TimeNs last = -1;
  double first_mean = -1, last_mean = -1;
  while (src.read(buf.data(), &info) == FrameSource::ReadResult::kFrame) {
    EXPECT_GT(info.t_capture_ns, last);
    last = info.t_capture_ns;
    double m = 0;
    for (auto b : buf) m += b;
    m /= buf.size();
    if (first_mean < 0) first_mean = m;
    last_mean = m;
    ++frames;
  }
  EXPECT_EQ(frames, 20);
  EXPECT_NEAR(first_mean, 0, 3);
  EXPECT_NEAR(last_mean, 190, 3) << "grey content survives (MJPG is lossy, within 3 levels)";
  EXPECT_NEAR(static_cast<double>(last), 19 / 25.0 * 1e9, 2e6) << "presentation time of frame 19";

  VideoCaptureSource wrong(path.string(), w * 2, h);  // the rig expects another size
  EXPECT_EQ(wrong.read(buf.data(), &info), FrameSource::ReadResult::kRejected);
  EXPECT_EQ(info.reject, FrameReject::kBadSize);
  EXPECT_THROW(VideoCaptureSource("/nonexistent/video.avi", w, h), std::runtime_error);
}
