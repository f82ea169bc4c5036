#include "pipeline/voxel/ray_carver.h"

#include <cmath>
#include <stdexcept>
#include <string>

namespace echosight {
namespace {

// Voxel coordinates stay this far inside the key's +-2^20 so a clipped ray's last voxel still
// packs.
constexpr double kKeyLimit = static_cast<double>(1 << 20) - 2.0;

// Shortens [0, t_stop] (parameter in metres along unit dir from s) so that the ray stays in
// |coordinate| < kKeyLimit voxels; false when its start is outside already.
bool clip_to_key_range(const double* g0, const double* dir_vox, double* t_stop) noexcept {
  for (int a = 0; a < 3; ++a) {
    if (!(std::fabs(g0[a]) < kKeyLimit)) return false;
    if (dir_vox[a] == 0) continue;
    const double bound = dir_vox[a] > 0 ? kKeyLimit : -kKeyLimit;
    const double t = (bound - g0[a]) / dir_vox[a];
    if (t < *t_stop) *t_stop = t;
  }
  return true;
}

}  // namespace

RayCarver::RayCarver(const OccupancyParams& p, double voxel_size_m)
    : voxel_size_(voxel_size_m),
      inv_voxel_(1.0 / voxel_size_m),
      margin_(p.carve_margin_m),
      radius2_(p.carve_radius_m * p.carve_radius_m),
      max_ray_(p.max_ray_m),
      graze_run_(p.graze_run),
      graze_recent_(static_cast<std::uint32_t>(p.graze_recent_frames)) {
  if (!(voxel_size_m > 0) || !std::isfinite(voxel_size_m))
    throw std::invalid_argument("voxel.size_m must be positive");
  if (!(p.carve_margin_m >= 0) || !(p.carve_radius_m > 0) || !(p.max_ray_m > 0))
    throw std::invalid_argument(
        "voxel.occupancy: carve_margin_m >= 0, carve_radius_m > 0 and max_ray_m > 0 needed");
  if (p.graze_run < 0 || p.graze_run > kMaxGrazeRun)
    throw std::invalid_argument("voxel.occupancy.graze_run must lie in [0, " +
                                std::to_string(kMaxGrazeRun) + "]");
  if (p.graze_recent_frames < 0)
    throw std::invalid_argument("voxel.occupancy.graze_recent_frames must be >= 0");
}

CarveCounts RayCarver::carve(VoxelHash* map, const BeamRay* rays, std::uint32_t n,
                             std::uint32_t frame) noexcept {
  CarveCounts c;
  for (std::uint32_t i = 0; i < n; ++i) carve_one(map, rays[i], frame, &c);
  totals_.rays += c.rays;
  totals_.rays_non_finite += c.rays_non_finite;
  totals_.rays_clipped += c.rays_clipped;
  totals_.voxels_visited += c.voxels_visited;
  totals_.voxel_updates += c.voxel_updates;
  totals_.voxels_grazed += c.voxels_grazed;
  return c;
}

void RayCarver::carve_one(VoxelHash* map, const BeamRay& r, std::uint32_t frame,
                          CarveCounts* c) noexcept {
  double s[3], d[3];
  for (int a = 0; a < 3; ++a) {
    s[a] = r.start[a];
    d[a] = static_cast<double>(r.end[a]) - s[a];
  }
  if (!(std::isfinite(d[0]) && std::isfinite(d[1]) && std::isfinite(d[2]))) {
    ++c->rays_non_finite;  // NaN or inf in either end: the subtraction carries it
    return;
  }
  const double length = std::sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
  if (!(length > 0)) return;
  for (double& v : d) v /= length;
  double stop = r.hit ? length - margin_ : length;  // metres along the ray
  if (stop <= 0) return;
  ++c->rays;
  bool clipped = false;
  if (stop > max_ray_) {
    stop = max_ray_;
    clipped = true;
  }
  // The DDA in voxel units: g = s / voxel_size; d is a unit direction, so the parameter t
  // in voxel lengths is metres * inv_voxel_.
  double g0[3];
  for (int a = 0; a < 3; ++a) g0[a] = s[a] * inv_voxel_;
  const double* dv = d;
  double t_end = stop * inv_voxel_;
  const double before = t_end;
  if (!clip_to_key_range(g0, dv, &t_end)) {
    ++c->rays_clipped;
    return;
  }
  if (t_end < before) clipped = true;
  if (clipped) ++c->rays_clipped;

  std::int64_t ix[3], step[3];
  double t_max[3], t_delta[3];
  for (int a = 0; a < 3; ++a) {
    ix[a] = static_cast<std::int64_t>(std::floor(g0[a]));
    if (dv[a] > 0) {
      step[a] = 1;
      t_max[a] = (static_cast<double>(ix[a] + 1) - g0[a]) / dv[a];
      t_delta[a] = 1.0 / dv[a];
    } else if (dv[a] < 0) {
      step[a] = -1;
      t_max[a] = (static_cast<double>(ix[a]) - g0[a]) / dv[a];
      t_delta[a] = -1.0 / dv[a];
    } else {
      step[a] = 0;
      t_max[a] = t_delta[a] = INFINITY;
    }
  }
  const double stop_m = t_end * voxel_size_;
  // The voxels the beam passes close to, in a row (the grazing cue): spared when the row
  // reaches graze_run and one of them was hit within graze_recent_frames (the surface is being
  // seen now), carved otherwise. Without the cue every row has length 1.
  Voxel* row[kMaxGrazeRun];
  int row_n = 0, row_gap = 0;
  bool grazing = false, recent = false;
  const auto carve_held = [&]() noexcept {
    for (int i = 0; i < row_n; ++i)
      if (map->apply_miss(row[i], frame)) ++c->voxel_updates;
    row_n = 0;
  };
  const auto end_row = [&]() noexcept {
    carve_held();
    row_gap = 0;
    grazing = recent = false;
  };
  for (;;) {
    bool near = false;
    std::uint64_t key;
    ++c->voxels_visited;
    if (map->block_may_hold(ix[0], ix[1], ix[2]) &&
        VoxelHash::pack_key(ix[0], ix[1], ix[2], &key)) {
      if (Voxel* v = map->lookup(key)) {
        // Where the beam passes the voxel's points: before the carve stop, and close to them.
        double w[3], along = 0, w2 = 0;
        for (int a = 0; a < 3; ++a) {
          w[a] = static_cast<double>(v->mean[a]) - s[a];
          along += w[a] * d[a];
          w2 += w[a] * w[a];
        }
        if (along >= 0 && along <= stop_m && w2 - along * along <= radius2_) {
          near = true;
          if (graze_run_ == 0) {
            if (map->apply_miss(v, frame)) ++c->voxel_updates;
          } else if (grazing) {
            ++c->voxels_grazed;  // the row is long enough already: no need to hold it
          } else {
            row[row_n++] = v;
            recent = recent || graze_recent_ == 0 || frame - v->last_frame <= graze_recent_;
            if (row_n >= graze_run_ && recent) {
              grazing = true;
              c->voxels_grazed += static_cast<std::uint64_t>(row_n);
              row_n = 0;
            } else if (row_n == kMaxGrazeRun) {
              carve_held();  // a long row of a surface nobody saw lately: carved as it goes
            }
          }
        }
      }
    }
    if (graze_run_ > 0 && !near && (row_n > 0 || grazing) && ++row_gap > 1) end_row();
    if (near) row_gap = 0;
    const int a =
        t_max[0] < t_max[1] ? (t_max[0] < t_max[2] ? 0 : 2) : (t_max[1] < t_max[2] ? 1 : 2);
    if (t_max[a] > t_end) break;
    ix[a] += step[a];
    t_max[a] += t_delta[a];
  }
  end_row();
}

}  // namespace echosight
