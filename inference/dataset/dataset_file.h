#pragma once
// The segmentation dataset on disk: one file per split (train.esseg, val.esseg, test.esseg),
// fixed-size records; layout in docs/file-formats.md ("Segmentation dataset"). Little-endian.
#include <cstdint>
#include <cstdio>
#include <string>
#include <vector>

#include "inference/checked_file.h"

namespace echosight::seg {

inline constexpr char kDatasetMagic[8] = {'E', 'S', 'S', 'E', 'G', 'D', 'S', '\0'};
inline constexpr std::uint32_t kDatasetVersion = 1;

enum class Split : std::uint32_t { kTrain = 0, kVal = 1, kTest = 2 };
const char* split_file_name(Split s) noexcept;  // "train.esseg", ...
const char* split_name(Split s) noexcept;       // "train", "val", "test" (objects.csv, metrics)

struct DatasetSample {
  std::uint32_t object_id = 0;
  std::uint8_t family = 0;   // ObjectFamily, or 2 for a loaded mesh
  std::uint8_t variant = 0;  // SceneVariant
  float centre[3] = {0, 0, 0};
  float scale = 1;
  std::vector<float> xyz;            // points * 3, normalised (see scene.h)
  std::vector<std::uint8_t> labels;  // points
};

struct DatasetHeader {
  std::uint32_t class_count = 0;
  std::uint32_t points = 0;
  Split split = Split::kTrain;
  std::uint64_t seed = 0;
  std::uint64_t sample_count = 0;
};

// Streams `header.sample_count` samples into a file; the CRC-32 trailer is written by finish().
class DatasetWriter {
 public:
  // Empty string on success, else the error.
  std::string open(const std::string& path, const DatasetHeader& header);
  std::string append(const DatasetSample& s);
  std::string finish();

 private:
  CrcFileWriter out_;
  DatasetHeader header_{};
  std::uint64_t written_ = 0;
};

struct DatasetRead {
  DatasetHeader header;
  std::vector<DatasetSample> samples;
  std::string error;  // empty on success; else "<path>: what was wrong"
};
// Reads and checks a whole split file (magic, version, sizes, labels < class_count, checksum).
DatasetRead read_dataset(const std::string& path);

// One split of several dataset folders joined, in the order given (echosight-train-seg --data A
// --data B, e.g. centroid clouds and scan clouds): each DIR/split_file_name(split) is read as
// above, and every file must have the first's class count and points per cloud (the error names
// the file that differs). Samples keep their own object ids; the header is the first file's with
// the joined sample count.
DatasetRead read_datasets(const std::vector<std::string>& dirs, Split split);

}  // namespace echosight::seg
