#include "pipeline/sim/truth.h"

#include <bit>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <memory>
#include <stdexcept>
#include <unordered_set>

namespace echosight {

std::vector<TruthPoint> visible_surface(const Scene& scene, const Trajectory& trajectory,
                                        const Rig& rig, int beams,
                                        const VisibleSurfaceOptions& opt) {
  if (beams < 1) throw std::invalid_argument("visible_surface: beams must be >= 1");
  if (!(opt.fps > 0) || !(opt.grid_m > 0) || !(opt.depth_scale > 0))
    throw std::invalid_argument("visible_surface: fps, grid_m and depth_scale must be > 0");
  const std::uint64_t frames =
      opt.frames
          ? opt.frames
          : static_cast<std::uint64_t>(std::floor(trajectory.duration_s() * opt.fps + 1e-9)) + 1;
  const Eigen::Affine3d image_to_flange = rig.probe_to_flange * rig.image_to_probe;
  const double r0 = rig.fan.radius_start_px, r1 = rig.fan.radius_stop_px;

  std::vector<TruthPoint> out;
  std::unordered_set<std::uint64_t> cells;
  cells.reserve(1 << 20);
  for (std::uint64_t k = 0; k < frames; ++k) {
    const double t_s =
        static_cast<double>(std::llround(static_cast<double>(k) * 1e9 / opt.fps)) * 1e-9;
    const Eigen::Affine3d image_to_base = trajectory.flange_to_base(t_s) * image_to_flange;
    for (int b = 0; b < beams; ++b) {
      double sx, sy, dx, dy;
      rig.fan.beam(b, beams, &sx, &sy, &dx, &dy);
      // The same mapping the back-projector applies: pixel start + r * pixel direction.
      const Eigen::Vector3d o = image_to_base * Eigen::Vector3d(sx, sy, 0);
      const Eigen::Vector3d dv = image_to_base.linear() * Eigen::Vector3d(dx, dy, 0);
      const double scale = dv.norm();  // metres per pixel of range
      const Eigen::Vector3d d = dv / scale;
      const double t0 = r0 * scale, t1 = t0 + (r1 - r0) * scale / opt.depth_scale;
      RayCast rc;
      scene.cast(o, d, t0, t1, &rc);
      if (!rc.first.hit) continue;
      const Eigen::Vector3d p = o + rc.first.t * d;
      const auto cell = [&](int i) {
        return static_cast<std::uint64_t>(static_cast<std::int64_t>(std::floor(p[i] / opt.grid_m)) +
                                          (1 << 20)) &
               0x1fffff;
      };
      const std::uint64_t key = cell(0) | (cell(1) << 21) | (cell(2) << 42);
      if (cells.insert(key).second) out.push_back({p, rc.first.label, rc.first.object});
    }
  }
  return out;
}

std::vector<TruthPoint> visible_surface(const Simulation& sim, int beams, double grid_m) {
  VisibleSurfaceOptions opt;
  opt.fps = sim.config().fps;
  opt.frames = sim.frame_count();
  opt.grid_m = grid_m;
  opt.depth_scale =
      sim.config().render.scanner_speed_of_sound_mps / sim.config().render.speed_of_sound_mps;
  return visible_surface(sim.scene(), sim.trajectory(), sim.rig(), beams, opt);
}

void write_truth_ply(const std::string& path, const std::vector<TruthPoint>& points,
                     const std::string& what) {
  std::unique_ptr<std::FILE, int (*)(std::FILE*)> f(std::fopen(path.c_str(), "wb"), &std::fclose);
  if (!f) throw std::runtime_error(path + ": cannot open for writing: " + std::strerror(errno));
  std::string comment = what;
  for (char& c : comment)
    if (c == '\n' || c == '\r') c = ' ';
  const std::string header = "ply\nformat binary_little_endian 1.0\ncomment echosight simulator " +
                             comment + "\nelement vertex " + std::to_string(points.size()) +
                             "\nproperty float x\nproperty float y\nproperty float z\n"
                             "property uchar label\nend_header\n";
  bool ok = std::fwrite(header.data(), 1, header.size(), f.get()) == header.size();
  // 13 bytes per vertex, little endian (the only byte order this project builds for; checked).
  static_assert(std::endian::native == std::endian::little, "PLY writer assumes little endian");
  std::vector<unsigned char> buf;
  buf.reserve(13 * 4096);
  for (std::size_t i = 0; ok && i < points.size(); ++i) {
    unsigned char rec[13];
    for (int k = 0; k < 3; ++k) {
      const float v = static_cast<float>(points[i].position[k]);
      std::memcpy(rec + 4 * k, &v, 4);
    }
    rec[12] = points[i].label;
    buf.insert(buf.end(), rec, rec + 13);
    if (buf.size() >= 13 * 4096 || i + 1 == points.size()) {
      ok = std::fwrite(buf.data(), 1, buf.size(), f.get()) == buf.size();
      buf.clear();
    }
  }
  if (!ok) throw std::runtime_error(path + ": write failed: " + std::strerror(errno));
  if (std::fclose(f.release()) != 0)
    throw std::runtime_error(path + ": close failed: " + std::strerror(errno));
}

}  // namespace echosight
