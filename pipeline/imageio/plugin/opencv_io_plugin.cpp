// libechosight_opencv_io.so: OpenCV's image and video I/O (imgcodecs, videoio) for the loader
// in pipeline/imageio/opencv_io.cpp. Why a plugin: those two libraries bring about 225 shared
// libraries with them (GDAL, FFmpeg, GStreamer ...), and mapping them cost every process that
// links them 0.16 s of start-up (0.34 s under ASan), the daemon included, whether or not its
// configuration reads images or video. Only a process that does now loads them.
#include <opencv2/imgcodecs.hpp>
#include <opencv2/videoio.hpp>

#include "pipeline/imageio/opencv_io_abi.h"

namespace {

using echosight::imageio::OpenCvIoTable;

cv::Mat imread(const std::string& path, int flags) { return cv::imread(path, flags); }
bool imwrite(const std::string& path, const cv::Mat& img, const std::vector<int>& params) {
  return cv::imwrite(path, img, params);
}
bool imencode(const std::string& ext, const cv::Mat& img, std::vector<std::uint8_t>* buf,
              const std::vector<int>& params) {
  return cv::imencode(ext, img, *buf, params);
}
cv::Mat imdecode(const std::vector<std::uint8_t>& buf, int flags) {
  return cv::imdecode(buf, flags);
}

void* capture_open(const std::string& uri, int api) {
  auto* cap = new cv::VideoCapture;
  if (!cap->open(uri, api) || !cap->isOpened()) {
    delete cap;
    return nullptr;
  }
  return cap;
}
bool capture_read(void* cap, cv::Mat* frame) {
  return static_cast<cv::VideoCapture*>(cap)->read(*frame);
}
double capture_get(const void* cap, int prop) {
  return static_cast<const cv::VideoCapture*>(cap)->get(prop);
}
bool capture_set(void* cap, int prop, double value) {
  return static_cast<cv::VideoCapture*>(cap)->set(prop, value);
}
void capture_close(void* cap) { delete static_cast<cv::VideoCapture*>(cap); }

void* writer_open(const std::string& path, int fourcc, double fps, int width, int height,
                  bool is_color) {
  auto* w = new cv::VideoWriter(path, fourcc, fps, cv::Size(width, height), is_color);
  if (!w->isOpened()) {
    delete w;
    return nullptr;
  }
  return w;
}
void writer_write(void* w, const cv::Mat& frame) { static_cast<cv::VideoWriter*>(w)->write(frame); }
void writer_close(void* w) { delete static_cast<cv::VideoWriter*>(w); }

constexpr OpenCvIoTable kTable{
    echosight::imageio::kOpenCvIoAbiVersion,
    CV_VERSION,
    imread,
    imwrite,
    imencode,
    imdecode,
    capture_open,
    capture_read,
    capture_get,
    capture_set,
    capture_close,
    writer_open,
    writer_write,
    writer_close,
};

}  // namespace

extern "C" __attribute__((visibility("default"))) const OpenCvIoTable* echosight_opencv_io_table() {
  return &kTable;
}
