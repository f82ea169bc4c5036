#include "pipeline/output/cloud_writers.h"

#include <bit>
#include <cstring>
#include <fstream>
#include <stdexcept>
#include <vector>

namespace echosight {
namespace {

#pragma pack(push, 1)
struct Record {
  float x, y, z, intensity;
  std::uint32_t count;
  float confidence;
  std::uint32_t label;
};
#pragma pack(pop)
static_assert(sizeof(Record) == 28);
static_assert(std::endian::native == std::endian::little, "writers assume a little-endian host");

std::vector<Record> records(const Voxel* v, std::size_t n, const std::uint8_t* labels) {
  std::vector<Record> r(n);
  for (std::size_t i = 0; i < n; ++i)
    r[i] = {v[i].mean[0], v[i].mean[1],      v[i].mean[2],           v[i].intensity_mean(),
            v[i].count,   v[i].confidence(), labels ? labels[i] : 0u};
  return r;
}

void finish(std::ofstream& f, const std::string& path) {
  f.close();
  if (!f) throw std::runtime_error(path + ": write failed");
}

}  // namespace

void write_cloud_ply(const std::string& path, const Voxel* voxels, std::size_t n,
                     const std::string& comment, const std::uint8_t* labels) {
  std::ofstream f(path, std::ios::binary);
  if (!f) throw std::runtime_error(path + ": cannot open for writing");
  f << "ply\nformat binary_little_endian 1.0\n";
  if (!comment.empty()) f << "comment " << comment << "\n";
  f << "element vertex " << n << "\n"
    << "property float x\nproperty float y\nproperty float z\n"
    << "property float intensity\nproperty uint count\nproperty float confidence\n"
    << "property uint label\nend_header\n";
  const std::vector<Record> r = records(voxels, n, labels);
  f.write(reinterpret_cast<const char*>(r.data()),
          static_cast<std::streamsize>(r.size() * sizeof(Record)));
  finish(f, path);
}

void write_cloud_pcd(const std::string& path, const Voxel* voxels, std::size_t n,
                     const std::uint8_t* labels) {
  std::ofstream f(path, std::ios::binary);
  if (!f) throw std::runtime_error(path + ": cannot open for writing");
  f << "# .PCD v0.7 - Point Cloud Data file format\n"
    << "VERSION 0.7\nFIELDS x y z intensity count confidence label\nSIZE 4 4 4 4 4 4 4\n"
    << "TYPE F F F F U F U\nCOUNT 1 1 1 1 1 1 1\nWIDTH " << n
    << "\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS " << n << "\nDATA binary\n";
  const std::vector<Record> r = records(voxels, n, labels);
  f.write(reinterpret_cast<const char*>(r.data()),
          static_cast<std::streamsize>(r.size() * sizeof(Record)));
  finish(f, path);
}

}  // namespace echosight
