#include "sim/simulation.h"

#include <cmath>
#include <stdexcept>

namespace echosight {

namespace {
const SimConfig& validated(const SimConfig& cfg) {
  const std::string e = cfg.validate();
  if (!e.empty()) throw std::invalid_argument(e);
  return cfg;
}
}  // namespace

Simulation::Simulation(const SimConfig& cfg, int)
    : cfg_(validated(cfg)),
      rig_{cfg.fan, cfg.image_to_probe, cfg.probe_to_flange},
      scene_(cfg.scene, cfg.seed),
      trajectory_(cfg.trajectory, scene_.objects_box(), cfg.probe_to_flange) {
  // Frames at k / fps for every k with k / fps <= duration (the scan's last pose included).
  frame_count_ =
      static_cast<std::uint64_t>(std::floor(trajectory_.duration_s() * cfg.fps + 1e-9)) + 1;
  const double last_frame_s = static_cast<double>(frame_count_ - 1) / cfg.fps;
  pose_count_ = static_cast<std::uint64_t>(
                    std::floor((last_frame_s + cfg.pose_tail_s) * cfg.pose_rate_hz + 1e-9)) +
                1;
}

std::shared_ptr<const Simulation> Simulation::create(const SimConfig& cfg) {
  return std::make_shared<const Simulation>(cfg, 0);
}

TimeNs Simulation::frame_time_ns(std::uint64_t k) const noexcept {
  return static_cast<TimeNs>(std::llround(static_cast<double>(k) * 1e9 / cfg_.fps));
}

TimeNs Simulation::pose_time_ns(std::uint64_t k) const noexcept {
  return static_cast<TimeNs>(std::llround(static_cast<double>(k) * 1e9 / cfg_.pose_rate_hz));
}

}  // namespace echosight
