#include "pipeline/output/cloud_writers.h"

#include <bit>
#include <cstdio>
#include <stdexcept>
#include <vector>

#include "pipeline/output/atomic_file.h"

namespace echosight {

static_assert(std::endian::native == std::endian::little, "writers assume a little-endian host");

std::size_t format_cloud_ply_header(char* buf, std::size_t cap, std::size_t n,
                                    const char* comment) noexcept {
  const int w =
      std::snprintf(buf, cap,
                    "ply\nformat binary_little_endian 1.0\n%s%s%selement vertex %zu\n"
                    "property float x\nproperty float y\nproperty float z\n"
                    "property float intensity\nproperty uint count\nproperty float confidence\n"
                    "property uint label\nend_header\n",
                    *comment ? "comment " : "", comment, *comment ? "\n" : "", n);
  return w < 0 || static_cast<std::size_t>(w) >= cap ? 0 : static_cast<std::size_t>(w);
}

std::size_t format_cloud_pcd_header(char* buf, std::size_t cap, std::size_t n) noexcept {
  const int w = std::snprintf(
      buf, cap,
      "# .PCD v0.7 - Point Cloud Data file format\n"
      "VERSION 0.7\nFIELDS x y z intensity count confidence label\nSIZE 4 4 4 4 4 4 4\n"
      "TYPE F F F F U F U\nCOUNT 1 1 1 1 1 1 1\nWIDTH %zu\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\n"
      "POINTS %zu\nDATA binary\n",
      n, n);
  return w < 0 || static_cast<std::size_t>(w) >= cap ? 0 : static_cast<std::size_t>(w);
}

CloudRecord cloud_record(const Voxel& v, std::uint8_t label) noexcept {
  return {v.mean[0], v.mean[1], v.mean[2], v.intensity_mean(), v.count, v.confidence(), label};
}

namespace {

void write_cloud(const std::string& path, const char* header, std::size_t header_size,
                 const Voxel* v, std::size_t n, const std::uint8_t* labels) {
  if (header_size == 0) throw std::runtime_error(path + ": header too long (the comment)");
  std::vector<CloudRecord> r(n);
  for (std::size_t i = 0; i < n; ++i) r[i] = cloud_record(v[i], labels ? labels[i] : 0);
  AtomicFile f(path);
  if (!(f.begin() && f.write(header, header_size) &&
        f.write(r.data(), r.size() * sizeof(CloudRecord)) && f.commit()))
    throw std::runtime_error(f.error());
}

}  // namespace

void write_cloud_ply(const std::string& path, const Voxel* voxels, std::size_t n,
                     const std::string& comment, const std::uint8_t* labels) {
  char header[1024];
  write_cloud(path, header, format_cloud_ply_header(header, sizeof header, n, comment.c_str()),
              voxels, n, labels);
}

void write_cloud_pcd(const std::string& path, const Voxel* voxels, std::size_t n,
                     const std::uint8_t* labels) {
  char header[512];
  write_cloud(path, header, format_cloud_pcd_header(header, sizeof header, n), voxels, n, labels);
}

}  // namespace echosight
