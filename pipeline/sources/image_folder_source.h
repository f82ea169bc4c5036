#pragma once
// ImageFolderSource: a folder of images plus `frames.csv` with lines `index,t_ns,file`
// (index: the frame's number; t_ns: capture time, ns of a monotonic clock shared with the pose
// log; file: image path relative to the folder, any format OpenCV's imread reads: PNG, BMP,
// TIFF, JPEG, PGM). 8-bit grey, BGR or BGRA images are accepted (colour is converted to grey);
// anything else is rejected as bad_type, a size other than the configured one as bad_size, an
// unreadable image or malformed line as corrupt. See docs/file-formats.md.
// Allocation: cv::imread allocates inside OpenCV for every frame (documented exception to the
// steady-state rule; the simulator and .mha sources do not allocate).
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "pipeline/sources/frame_source.h"

namespace echosight {

class ImageFolderSource final : public FrameSource {
 public:
  // Reads and checks frames.csv at once (throws naming the line); opens the first image to
  // learn the frame size unless width/height are given (> 0).
  ImageFolderSource(const std::string& folder, int width, int height);
  const char* name() const override { return "folder"; }
  int width() const override { return width_; }
  int height() const override { return height_; }
  std::optional<TimeNs> first_timestamp_ns() const override;
  std::optional<std::uint64_t> frame_count() const override { return entries_.size(); }
  ReadResult read(std::uint8_t* dst, FrameInfo* info) noexcept override;

  struct Entry {
    std::uint64_t index = 0;
    TimeNs t_ns = 0;
    std::string file;
    bool malformed = false;  // kept so the frame is counted as corrupt when its turn comes
  };
  const std::vector<Entry>& entries() const { return entries_; }

 private:
  std::string folder_;
  std::vector<Entry> entries_;
  std::size_t next_ = 0;
  int width_ = 0, height_ = 0;
  cv::Mat grey_;
};

// Converts an image OpenCV produced into width*height grey bytes at dst; returns kNone or why
// it could not (shared by the folder and video sources).
FrameReject copy_as_grey(const cv::Mat& img, int width, int height, std::uint8_t* dst,
                         cv::Mat* scratch);

}  // namespace echosight
