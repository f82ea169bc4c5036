#pragma once
// The table of functions the OpenCV image / video I/O plugin (plugin/opencv_io_plugin.cpp,
// libechosight_opencv_io.so) hands to its loader (opencv_io.cpp). Both sides are built from
// this header by the same compiler in the same build, so the entries take C++ types (cv::Mat,
// std::string); only the entry point is extern "C". A change to the table bumps
// kOpenCvIoAbiVersion, and the loader refuses a plugin of another version.
#include <cstdint>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

namespace echosight::imageio {

inline constexpr std::uint32_t kOpenCvIoAbiVersion = 1;

struct OpenCvIoTable {
  std::uint32_t abi_version;   // kOpenCvIoAbiVersion of the plugin's build
  const char* opencv_version;  // CV_VERSION the plugin was built against
  // cv::imread / imwrite / imencode / imdecode; may throw cv::Exception as OpenCV does.
  cv::Mat (*imread)(const std::string& path, int flags);
  bool (*imwrite)(const std::string& path, const cv::Mat& img, const std::vector<int>& params);
  bool (*imencode)(const std::string& ext, const cv::Mat& img, std::vector<std::uint8_t>* buf,
                   const std::vector<int>& params);
  cv::Mat (*imdecode)(const std::vector<std::uint8_t>& buf, int flags);
  // cv::VideoCapture behind an opaque handle; capture_open returns nullptr when OpenCV cannot
  // open the URI with that back end.
  void* (*capture_open)(const std::string& uri, int api_preference);
  bool (*capture_read)(void* capture, cv::Mat* frame);
  double (*capture_get)(const void* capture, int prop);
  bool (*capture_set)(void* capture, int prop, double value);
  void (*capture_close)(void* capture);
  // cv::VideoWriter likewise (recordings the tests and tools write).
  void* (*writer_open)(const std::string& path, int fourcc, double fps, int width, int height,
                       bool is_color);
  void (*writer_write)(void* writer, const cv::Mat& frame);
  void (*writer_close)(void* writer);
};

}  // namespace echosight::imageio

// The plugin's one exported symbol.
extern "C" const echosight::imageio::OpenCvIoTable* echosight_opencv_io_table();
