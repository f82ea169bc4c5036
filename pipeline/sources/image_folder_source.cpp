#include "pipeline/sources/image_folder_source.h"

#include <fstream>
#include <opencv2/imgproc.hpp>
#include <sstream>
#include <stdexcept>

#include "pipeline/imageio/opencv_io.h"

namespace echosight {

FrameReject copy_as_grey(const cv::Mat& img, int width, int height, std::uint8_t* dst,
                         cv::Mat* scratch) {
  if (img.empty()) return FrameReject::kCorrupt;
  if (img.depth() != CV_8U) return FrameReject::kBadType;
  if (img.cols != width || img.rows != height) return FrameReject::kBadSize;
  cv::Mat out(height, width, CV_8UC1, dst);
  switch (img.channels()) {
    case 1:
      img.copyTo(out);
      break;
    case 3:
      cv::cvtColor(img, *scratch, cv::COLOR_BGR2GRAY);
      scratch->copyTo(out);
      break;
    case 4:
      cv::cvtColor(img, *scratch, cv::COLOR_BGRA2GRAY);
      scratch->copyTo(out);
      break;
    default:
      return FrameReject::kBadType;
  }
  return FrameReject::kNone;
}

ImageFolderSource::ImageFolderSource(const std::string& folder, int width, int height)
    : folder_(folder), width_(width), height_(height) {
  imageio::require();  // a missing plugin stops the start here, not every frame as corrupt
  const std::string csv = folder + "/frames.csv";
  std::ifstream in(csv);
  if (!in) throw std::runtime_error(csv + ": cannot open (an image folder needs frames.csv)");
  std::string line;
  int line_no = 0;
  while (std::getline(in, line)) {
    ++line_no;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line.empty() || line[0] == '#' || line.rfind("index", 0) == 0) continue;
    Entry e;
    std::istringstream ls(line);
    std::string a, b;
    if (!std::getline(ls, a, ',') || !std::getline(ls, b, ',') || !std::getline(ls, e.file) ||
        e.file.empty()) {
      e.malformed = true;
    } else {
      try {
        std::size_t pa = 0, pb = 0;
        e.index = std::stoull(a, &pa);
        e.t_ns = std::stoll(b, &pb);
        if (pa != a.size() || pb != b.size()) e.malformed = true;
      } catch (const std::exception&) {
        e.malformed = true;
      }
    }
    if (e.malformed) e.file = csv + " line " + std::to_string(line_no);
    entries_.push_back(std::move(e));
  }
  if (entries_.empty()) throw std::runtime_error(csv + ": no frames listed");
  if (width_ <= 0 || height_ <= 0) {
    for (const Entry& e : entries_) {
      if (e.malformed) continue;
      const cv::Mat img = imageio::imread(folder_ + "/" + e.file, cv::IMREAD_UNCHANGED);
      if (img.empty()) throw std::runtime_error(folder_ + "/" + e.file + ": cannot read image");
      width_ = img.cols;
      height_ = img.rows;
      break;
    }
    if (width_ <= 0)
      throw std::runtime_error(csv + ": no well-formed line to learn the frame size from");
  }
}

std::optional<TimeNs> ImageFolderSource::first_timestamp_ns() const {
  for (const Entry& e : entries_)
    if (!e.malformed) return e.t_ns;
  return std::nullopt;
}

FrameSource::ReadResult ImageFolderSource::read(std::uint8_t* dst, FrameInfo* info) noexcept {
  if (next_ >= entries_.size()) return ReadResult::kEnd;
  const Entry& e = entries_[next_++];
  info->source_index = e.index;
  info->t_capture_ns = e.t_ns + shift_ns_;
  if (e.malformed) {
    info->reject = FrameReject::kCorrupt;
    return ReadResult::kRejected;
  }
  try {
    const cv::Mat img = imageio::imread(folder_ + "/" + e.file, cv::IMREAD_UNCHANGED);
    info->reject = copy_as_grey(img, width_, height_, dst, &grey_);
  } catch (const std::exception&) {
    info->reject = FrameReject::kCorrupt;
  }
  return info->reject == FrameReject::kNone ? ReadResult::kFrame : ReadResult::kRejected;
}

}  // namespace echosight
