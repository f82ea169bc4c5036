#pragma once
// OpenCV's image and video I/O (cv::imread / imwrite / imencode / imdecode, cv::VideoCapture,
// cv::VideoWriter), called through a plugin loaded on first use: libechosight_opencv_io.so
// (plugin/opencv_io_plugin.cpp). Nothing else in the project links opencv_imgcodecs or
// opencv_videoio: they bring ~225 shared libraries that every process paid for at start-up
// (0.16 s; 0.34 s under ASan), though most runs never read an image (docs/architecture.md,
// "The OpenCV I/O plugin").
//
// Where the plugin is looked for, in order (plugin_search_dirs):
//   1. $ECHOSIGHT_PLUGIN_DIR, when set (then nowhere else);
//   2. beside the installed program: <program's folder>/ECHOSIGHT_PLUGIN_RELDIR
//      (../lib/echosight for an install to a prefix);
//   3. the build tree's plugin folder (ECHOSIGHT_BUILD_PLUGIN_DIR), for programs run from it.
// A plugin that is missing, will not load or is of another ABI version is an error naming each
// place tried and why (std::runtime_error from require() and from every call).
//
// Thread safety: the first call loads the plugin once (std::call_once); the functions are as
// thread-safe as OpenCV's own. Flags and property codes are OpenCV's (cv::IMREAD_*, cv::CAP_*):
// the headers below declare them without linking the libraries.
#include <cstdint>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/videoio.hpp>
#include <string>
#include <vector>

namespace echosight::imageio {

// Loads the plugin if it is not loaded yet; throws std::runtime_error saying where it looked.
// Sources call it when they are made, so a missing plugin stops the start, not the first frame.
void require();

// The folders tried for a program at exe_path, in order (exposed for tests and error messages).
std::vector<std::string> plugin_search_dirs(const std::string& exe_path);
// The file name of the plugin in each of those folders.
inline constexpr const char* kPluginFile = "libechosight_opencv_io.so";

cv::Mat imread(const std::string& path, int flags = cv::IMREAD_COLOR);
bool imwrite(const std::string& path, const cv::Mat& img, const std::vector<int>& params = {});
bool imencode(const std::string& ext, const cv::Mat& img, std::vector<std::uint8_t>* buf,
              const std::vector<int>& params = {});
cv::Mat imdecode(const std::vector<std::uint8_t>& buf, int flags);

// cv::VideoWriter::fourcc without linking videoio.
constexpr int fourcc(char c1, char c2, char c3, char c4) {
  return (c1 & 255) + ((c2 & 255) << 8) + ((c3 & 255) << 16) + ((c4 & 255) << 24);
}

// cv::VideoCapture's calls that the sources use.
class VideoCapture {
 public:
  VideoCapture() = default;
  ~VideoCapture() { release(); }
  VideoCapture(const VideoCapture&) = delete;
  VideoCapture& operator=(const VideoCapture&) = delete;

  bool open(const std::string& uri, int api_preference);
  bool isOpened() const { return handle_ != nullptr; }
  bool read(cv::Mat& frame);
  double get(int prop) const;
  bool set(int prop, double value);
  void release() noexcept;

 private:
  void* handle_ = nullptr;
};

// cv::VideoWriter's calls that the tests and tools use.
class VideoWriter {
 public:
  VideoWriter(const std::string& path, int fourcc, double fps, cv::Size size, bool is_color = true);
  ~VideoWriter() { release(); }
  VideoWriter(const VideoWriter&) = delete;
  VideoWriter& operator=(const VideoWriter&) = delete;

  bool isOpened() const { return handle_ != nullptr; }
  void write(const cv::Mat& frame);
  void release() noexcept;

 private:
  void* handle_ = nullptr;
};

}  // namespace echosight::imageio
