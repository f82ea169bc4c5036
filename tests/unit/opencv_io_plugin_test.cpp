// OpenCV's image and video I/O through the plugin (pipeline/imageio/opencv_io.h): the calls
// reach OpenCV, the programs do not map imgcodecs / videoio themselves, and a plugin that is
// missing or wrong stops the daemon at start with the places it looked.
#include <gtest/gtest.h>
#include <stdlib.h>

#include <filesystem>
#include <fstream>
#include <string>

#include "pipeline/imageio/opencv_io.h"
#include "tests/unit/shell.h"

namespace fs = std::filesystem;
using namespace echosight;

namespace {

fs::path plugin_test_dir(const std::string& name) {
  const fs::path d =
      fs::temp_directory_path() / ("es_cvio_" + name + "_" + std::to_string(::getpid()));
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

}  // namespace

TEST(OpenCvIoPlugin, SearchIsTheEnvironmentElseBesideTheProgramThenTheBuildTree) {
  const char* saved = std::getenv("ECHOSIGHT_PLUGIN_DIR");
  const std::string keep = saved ? saved : "";
  ::unsetenv("ECHOSIGHT_PLUGIN_DIR");
  const auto dirs = imageio::plugin_search_dirs("/opt/rig/bin/echosightd");
  ASSERT_EQ(dirs.size(), 2u);
  EXPECT_EQ(dirs[0], "/opt/rig/" + std::string(ECHOSIGHT_PLUGIN_INSTALL_DIR));
  EXPECT_EQ(dirs[1], ECHOSIGHT_PLUGIN_BUILD_DIR);
  ::setenv("ECHOSIGHT_PLUGIN_DIR", "/srv/plugins", 1);
  EXPECT_EQ(imageio::plugin_search_dirs("/opt/rig/bin/echosightd"),
            std::vector<std::string>{"/srv/plugins"});
  if (saved)
    ::setenv("ECHOSIGHT_PLUGIN_DIR", keep.c_str(), 1);
  else
    ::unsetenv("ECHOSIGHT_PLUGIN_DIR");
}

TEST(OpenCvIoPlugin, ImagesAndVideoReachOpenCv) {
  const fs::path dir = plugin_test_dir("roundtrip");
  cv::Mat deep(40, 60, CV_16UC1);
  cv::randu(deep, 0, 65535);
  ASSERT_TRUE(imageio::imwrite((dir / "deep.png").string(), deep));
  const cv::Mat back = imageio::imread((dir / "deep.png").string(), cv::IMREAD_UNCHANGED);
  ASSERT_EQ(back.type(), CV_16UC1);
  EXPECT_EQ(cv::norm(back, deep, cv::NORM_INF), 0.0);
  EXPECT_TRUE(imageio::imread((dir / "none.png").string()).empty());

  cv::Mat bgr(30, 50, CV_8UC3, cv::Scalar(10, 200, 90));
  std::vector<std::uint8_t> png;
  ASSERT_TRUE(imageio::imencode(".png", bgr, &png));
  EXPECT_EQ(std::string(png.begin() + 1, png.begin() + 4), "PNG");
  EXPECT_EQ(cv::norm(imageio::imdecode(png, cv::IMREAD_COLOR), bgr, cv::NORM_INF), 0.0);

  const std::string avi = (dir / "clip.avi").string();
  {
    imageio::VideoWriter w(avi, imageio::fourcc('M', 'J', 'P', 'G'), 25.0, cv::Size(64, 48), false);
    ASSERT_TRUE(w.isOpened());
    for (int k = 0; k < 5; ++k) w.write(cv::Mat(48, 64, CV_8UC1, cv::Scalar(40 * k)));
  }
  imageio::VideoCapture cap;
  ASSERT_TRUE(cap.open(avi, cv::CAP_FFMPEG));
  EXPECT_EQ(cap.get(cv::CAP_PROP_FRAME_WIDTH), 64.0);
  EXPECT_EQ(cap.get(cv::CAP_PROP_FRAME_COUNT), 5.0);
  cv::Mat f;
  int n = 0;
  while (cap.read(f)) ++n;
  EXPECT_EQ(n, 5);
  cap.release();
  EXPECT_FALSE(cap.isOpened());
  EXPECT_FALSE(cap.read(f));
  EXPECT_FALSE(cap.open((dir / "missing.avi").string(), cv::CAP_FFMPEG));
  fs::remove_all(dir);
}

// The start-up cost the plugin removes comes back if a program links the libraries again.
TEST(OpenCvIoPlugin, TheDaemonDoesNotLinkOpenCvImageOrVideoIo) {
  const auto r = test::run_shell("ldd " + std::string(ECHOSIGHTD_PATH));
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_NE(r.output.find("libopencv_core"), std::string::npos) << r.output;
  EXPECT_EQ(r.output.find("libopencv_imgcodecs"), std::string::npos) << r.output;
  EXPECT_EQ(r.output.find("libopencv_videoio"), std::string::npos) << r.output;
}

TEST(OpenCvIoPlugin, MissingOrWrongPluginStopsTheDaemonNamingWhereItLooked) {
  const fs::path dir = plugin_test_dir("daemon");
  fs::create_directories(dir / "frames");
  std::ofstream(dir / "frames" / "frames.csv") << "index,t_ns,file\n0,0,f0.png\n";
  std::ofstream(dir / "poses.csv") << "t_ns,x,y,z,qw,qx,qy,qz\n";
  std::ofstream(dir / "run.toml") << "[frames]\nsource = \"folder\"\npath = \""
                                  << (dir / "frames").string() << "\"\n[poses]\nsource = \"csv\"\n"
                                  << "path = \"" << (dir / "poses.csv").string() << "\"\n";
  const fs::path plugins = dir / "plugins";
  fs::create_directories(plugins);
  const auto run = [&] {
    return test::run_shell("ECHOSIGHT_PLUGIN_DIR=" + plugins.string() + " " + ECHOSIGHTD_PATH +
                           " --config " + (dir / "run.toml").string() + " --out " +
                           (dir / "out").string());
  };
  const std::string where = (plugins / imageio::kPluginFile).string();
  auto r = run();
  EXPECT_NE(r.code, 0) << r.output;
  EXPECT_NE(r.output.find(where + ": no such file"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("ECHOSIGHT_PLUGIN_DIR"), std::string::npos) << r.output;

  std::ofstream(plugins / imageio::kPluginFile) << "not a shared library";
  r = run();
  EXPECT_NE(r.code, 0) << r.output;
  EXPECT_NE(r.output.find(where + ": "), std::string::npos) << r.output;
  EXPECT_EQ(r.output.find(where + ": no such file"), std::string::npos) << r.output;

  // A real shared library that is not the plugin.
  fs::remove(plugins / imageio::kPluginFile);
  const auto z = test::run_shell("ldconfig -p | grep -o '/[^ ]*libz\\.so\\.1$' | head -1");
  const std::string libz = z.output.substr(0, z.output.find('\n'));
  ASSERT_TRUE(fs::exists(libz)) << z.output;
  fs::copy_file(libz, plugins / imageio::kPluginFile);
  r = run();
  EXPECT_NE(r.code, 0) << r.output;
  EXPECT_NE(r.output.find(where + ": no echosight_opencv_io_table"), std::string::npos) << r.output;
  if (!HasFailure()) fs::remove_all(dir);
}
