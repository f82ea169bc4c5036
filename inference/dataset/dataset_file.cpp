#include "inference/dataset/dataset_file.h"

#include <cstring>
#include <iterator>

namespace echosight::seg {

namespace {
constexpr std::size_t kHeaderBytes = 8 + 4 + 4 + 4 + 4 + 8 + 8;
std::size_t record_bytes(std::uint32_t points) {
  return 4 + 1 + 1 + 2 + 16 + 13 * std::size_t{points};
}
}  // namespace

const char* split_name(Split s) noexcept {
  switch (s) {
    case Split::kTrain:
      return "train";
    case Split::kVal:
      return "val";
    case Split::kTest:
      return "test";
  }
  return "?";
}

const char* split_file_name(Split s) noexcept {
  switch (s) {
    case Split::kTrain:
      return "train.esseg";
    case Split::kVal:
      return "val.esseg";
    case Split::kTest:
      return "test.esseg";
  }
  return "?";
}

std::string DatasetWriter::open(const std::string& path, const DatasetHeader& h) {
  header_ = h;
  written_ = 0;
  if (std::string e = out_.open(path, kDatasetMagic, kDatasetVersion); !e.empty()) return e;
  out_.put_value(h.class_count);
  out_.put_value(h.points);
  out_.put_value(static_cast<std::uint32_t>(h.split));
  out_.put_value(h.seed);
  out_.put_value(h.sample_count);
  return out_.status();
}

std::string DatasetWriter::append(const DatasetSample& s) {
  if (!out_.is_open()) return "dataset writer not open";
  const std::string& path = out_.path();
  if (s.xyz.size() != 3 * std::size_t{header_.points} || s.labels.size() != header_.points)
    return path + ": sample has " + std::to_string(s.labels.size()) + " points, file holds " +
           std::to_string(header_.points);
  if (written_ == header_.sample_count) return path + ": more samples than the header declares";
  const std::uint16_t reserved = 0;
  out_.put_value(s.object_id);
  out_.put_value(s.family);
  out_.put_value(s.variant);
  out_.put_value(reserved);
  out_.put(s.centre, 12);
  out_.put_value(s.scale);
  out_.put(s.xyz.data(), 4 * s.xyz.size());
  out_.put(s.labels.data(), s.labels.size());
  ++written_;
  return out_.status();
}

std::string DatasetWriter::finish() {
  if (!out_.is_open()) return "dataset writer not open";
  if (written_ != header_.sample_count)
    return out_.path() + ": wrote " + std::to_string(written_) + " samples, header declares " +
           std::to_string(header_.sample_count);
  return out_.finish();
}

DatasetRead read_dataset(const std::string& path) {
  DatasetRead r;
  std::vector<unsigned char> buf;
  r.error = read_file_bytes(path, &buf);
  if (r.error.empty())
    r.error = check_magic_and_version(buf, path, kDatasetMagic, kDatasetVersion, kHeaderBytes,
                                      "segmentation dataset");
  if (!r.error.empty()) return r;
  r.header.class_count = load_le<std::uint32_t>(&buf[12]);
  r.header.points = load_le<std::uint32_t>(&buf[16]);
  r.header.split = static_cast<Split>(load_le<std::uint32_t>(&buf[20]));
  r.header.seed = load_le<std::uint64_t>(&buf[24]);
  r.header.sample_count = load_le<std::uint64_t>(&buf[32]);
  const std::size_t rec = record_bytes(r.header.points);
  if (r.header.points == 0 || r.header.sample_count > (buf.size() / rec) + 1 ||
      kHeaderBytes + r.header.sample_count * rec + 4 != buf.size()) {
    r.error = path + ": size " + std::to_string(buf.size()) + " bytes does not match " +
              std::to_string(r.header.sample_count) + " samples of " +
              std::to_string(r.header.points) + " points (truncated or corrupt)";
    return r;
  }
  if (!crc_matches(buf)) {
    r.error = path + ": checksum mismatch (corrupt file)";
    return r;
  }
  r.samples.resize(r.header.sample_count);
  const std::size_t P = r.header.points;
  for (std::size_t i = 0; i < r.samples.size(); ++i) {
    const unsigned char* p = &buf[kHeaderBytes + i * rec];
    DatasetSample& s = r.samples[i];
    s.object_id = load_le<std::uint32_t>(p);
    s.family = p[4];
    s.variant = p[5];
    std::memcpy(s.centre, p + 8, 12);
    std::memcpy(&s.scale, p + 20, 4);
    s.xyz.resize(3 * P);
    std::memcpy(s.xyz.data(), p + 24, 12 * P);
    s.labels.assign(p + 24 + 12 * P, p + 24 + 13 * P);
    for (std::uint8_t l : s.labels)
      if (l >= r.header.class_count) {
        r.error = path + ": sample " + std::to_string(i) + " has label " + std::to_string(l) +
                  " >= class count " + std::to_string(r.header.class_count);
        r.samples.clear();
        return r;
      }
  }
  return r;
}

DatasetRead read_datasets(const std::vector<std::string>& dirs, Split split) {
  DatasetRead joined;
  if (dirs.empty()) {
    joined.error = "no dataset folder given";
    return joined;
  }
  for (std::size_t i = 0; i < dirs.size(); ++i) {
    const std::string path = dirs[i] + "/" + split_file_name(split);
    DatasetRead r = read_dataset(path);
    if (!r.error.empty()) return r;
    if (i == 0) {
      joined.header = r.header;
    } else if (r.header.class_count != joined.header.class_count ||
               r.header.points != joined.header.points) {
      joined.error = path + ": " + std::to_string(r.header.class_count) + " classes, " +
                     std::to_string(r.header.points) + " points per cloud; " + dirs[0] + " has " +
                     std::to_string(joined.header.class_count) + " and " +
                     std::to_string(joined.header.points) + " (datasets joined must agree)";
      joined.samples.clear();
      return joined;
    }
    joined.samples.insert(joined.samples.end(), std::make_move_iterator(r.samples.begin()),
                          std::make_move_iterator(r.samples.end()));
  }
  joined.header.sample_count = joined.samples.size();
  return joined;
}

}  // namespace echosight::seg
