#include "pipeline/output/map_checkpoint.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <sstream>
#include <stdexcept>

#include "pipeline/output/atomic_file.h"

namespace echosight {

namespace {
constexpr const char* kProperties =
    "property int ix\nproperty int iy\nproperty int iz\n"
    "property float x\nproperty float y\nproperty float z\n"
    "property float intensity_sum\nproperty float intensity_max\n"
    "property uint count\nproperty uint first_frame\nproperty uint last_frame\n"
    "property float log_odds\nproperty uint last_miss_frame\nend_header\n";
}  // namespace

MapRecord map_record(const Voxel& v) noexcept {
  std::int64_t ix, iy, iz;
  VoxelHash::unpack_key(v.key, &ix, &iy, &iz);
  return {static_cast<std::int32_t>(ix),
          static_cast<std::int32_t>(iy),
          static_cast<std::int32_t>(iz),
          v.mean[0],
          v.mean[1],
          v.mean[2],
          v.intensity_sum,
          v.intensity_max,
          v.count,
          v.first_frame,
          v.last_frame,
          v.log_odds,
          v.last_miss_frame};
}

std::size_t format_map_ply_header(char* buf, std::size_t cap, std::size_t n,
                                  double voxel_size_m) noexcept {
  const int w = std::snprintf(buf, cap,
                              "ply\nformat binary_little_endian 1.0\n"
                              "comment echosight evidence map checkpoint (echosightd --resume)\n"
                              "comment voxel_size_m %.9g\nelement vertex %zu\n%s",
                              voxel_size_m, n, kProperties);
  return w < 0 || static_cast<std::size_t>(w) >= cap ? 0 : static_cast<std::size_t>(w);
}

void write_map_checkpoint(const std::string& path, const VoxelHash& map) {
  std::vector<MapRecord> r(map.size());
  for (std::size_t i = 0; i < r.size(); ++i) r[i] = map_record(map.stored(i));
  char header[1024];
  const std::size_t h = format_map_ply_header(header, sizeof header, r.size(), map.voxel_size());
  AtomicFile f(path);
  if (!(f.begin() && f.write(header, h) && f.write(r.data(), r.size() * sizeof(MapRecord)) &&
        f.commit()))
    throw std::runtime_error(f.error());
}

MapCheckpoint read_map_checkpoint(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  if (!f) throw std::runtime_error(path + ": cannot open");
  std::string line, header;
  MapCheckpoint out;
  long long n = -1;
  while (std::getline(f, line)) {
    header += line + "\n";
    if (header.size() > 4096) throw std::runtime_error(path + ": no end_header in 4 KiB");
    if (line.rfind("comment voxel_size_m ", 0) == 0)
      out.voxel_size_m = std::atof(line.c_str() + 21);
    if (line.rfind("element vertex ", 0) == 0) n = std::atoll(line.c_str() + 15);
    if (line == "end_header") break;
  }
  if (header.rfind("ply\nformat binary_little_endian 1.0\n", 0) != 0)
    throw std::runtime_error(path + ": not a binary little-endian PLY");
  if (header.find(kProperties) == std::string::npos || n < 0)
    throw std::runtime_error(path + ": not an echosight map.ply (another vertex layout)");
  if (!(out.voxel_size_m > 0) || !std::isfinite(out.voxel_size_m))
    throw std::runtime_error(path + ": no 'comment voxel_size_m' in the header");
  out.voxels.resize(static_cast<std::size_t>(n));
  MapRecord r;
  for (long long i = 0; i < n; ++i) {
    if (!f.read(reinterpret_cast<char*>(&r), sizeof r))
      throw std::runtime_error(path + ": truncated at vertex " + std::to_string(i) + " of " +
                               std::to_string(n));
    Voxel& v = out.voxels[static_cast<std::size_t>(i)];
    if (!VoxelHash::pack_key(r.ix, r.iy, r.iz, &v.key))
      throw std::runtime_error(path + ": vertex " + std::to_string(i) +
                               ": grid index out of range");
    const float fl[] = {r.x, r.y, r.z, r.intensity_sum, r.intensity_max, r.log_odds};
    for (float x : fl)
      if (!std::isfinite(x))
        throw std::runtime_error(path + ": vertex " + std::to_string(i) + ": non-finite value");
    v.mean[0] = r.x, v.mean[1] = r.y, v.mean[2] = r.z;
    v.intensity_sum = r.intensity_sum, v.intensity_max = r.intensity_max;
    v.count = r.count, v.first_frame = r.first_frame, v.last_frame = r.last_frame;
    v.log_odds = r.log_odds, v.last_miss_frame = r.last_miss_frame;
    out.last_frame = std::max(out.last_frame, r.last_frame);
  }
  return out;
}

}  // namespace echosight
