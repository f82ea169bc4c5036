#pragma once
// The completion dataset on disk (docs/file-formats.md, "Completion dataset"): one file per
// split (train.escmp, val.escmp, test.escmp), little-endian, a header, variable-length records
// (input points, then the zlib-compressed u16 ground-truth views) and a CRC-32 trailer.
// A reader refuses a bad magic, another version, truncation or trailing bytes, a bad checksum, a
// record whose views do not inflate to the header's size, and non-finite points, naming the file
// and the record.
#include <cstdint>
#include <cstdio>
#include <string>
#include <vector>

#include "inference/checked_file.h"
#include "inference/completion/multi_view.h"

namespace echosight::completion {

inline constexpr char kCompletionMagic[8] = {'E', 'S', 'C', 'M', 'P', 'D', 'S', '\0'};
inline constexpr std::uint32_t kCompletionVersion = 1;

struct CompletionHeader {
  std::uint32_t views = ViewRig::kViews;
  std::uint32_t height = 0, width = 0;
  float camera_distance = 3.0f;
  std::uint32_t split = 0;  // seg::Split: 0 train, 1 val, 2 test
  std::uint64_t seed = 0;
  std::uint64_t sample_count = 0;
};

struct CompletionSample {
  std::uint32_t object_id = 0;
  std::uint8_t family = 0;      // 0 airplane, 1 ship, 2 loaded mesh
  std::vector<float> input;     // N * 3, normalised frame
  float centre[3] = {0, 0, 0};  // metres = p * scale + centre
  float scale = 1;
  MultiView truth;  // header's views x height x width x 3
  std::size_t input_points() const noexcept { return input.size() / 3; }
};

class CompletionWriter {
 public:
  // Empty string on success, else the error.
  std::string open(const std::string& path, const CompletionHeader& header);
  std::string append(const CompletionSample& s);
  std::string finish();

 private:
  CrcFileWriter out_;
  CompletionHeader header_{};
  std::uint64_t written_ = 0;
};

struct CompletionRead {
  CompletionHeader header;
  std::vector<CompletionSample> samples;
  std::string error;  // empty on success; "<path>: what was wrong"
};
CompletionRead read_completion_dataset(const std::string& path);

}  // namespace echosight::completion
