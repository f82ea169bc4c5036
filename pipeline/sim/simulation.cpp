#include "pipeline/sim/simulation.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

#include "pipeline/sim/sim_random.h"

namespace echosight {

namespace {
const SimConfig& validated(const SimConfig& cfg) {
  const std::string e = cfg.validate();
  if (!e.empty()) throw std::invalid_argument(e);
  return cfg;
}
SimTrajectoryConfig seeded(SimTrajectoryConfig t, std::uint64_t seed) {
  t.freehand_seed = seed;
  return t;
}
// The middle of the transition that follows the trajectory's pass-th pass: nothing looks while
// the object goes, so every frame sees either the scene before or the scene after.
double removal_after_pass(const Trajectory& tr, int pass) {
  int passes = 0;
  for (const Trajectory::Segment& g : tr.segments()) {
    if (g.kind == Trajectory::Segment::Kind::kPass) {
      ++passes;
    } else if (passes == pass) {
      return g.t0 + 0.5 * g.duration;
    }
  }
  throw std::invalid_argument("sim.scene.remove_after_pass = " + std::to_string(pass) +
                              ": the trajectory has " + std::to_string(passes) +
                              " passes, and the removal needs a transition after the pass (at "
                              "most " +
                              std::to_string(std::max(0, passes - 1)) +
                              "; a freehand trajectory has no passes)");
}
}  // namespace

Simulation::Simulation(const SimConfig& cfg, int)
    : cfg_(validated(cfg)),
      rig_{cfg.fan, cfg.image_to_probe, cfg.probe_to_flange},
      scene_(cfg.scene, cfg.seed),
      trajectory_(seeded(cfg.trajectory, cfg.seed), scene_.objects_box(), cfg.probe_to_flange) {
  // Frames at k / fps for every k with k / fps <= duration (the scan's last pose included).
  frame_count_ =
      static_cast<std::uint64_t>(std::floor(trajectory_.duration_s() * cfg.fps + 1e-9)) + 1;
  const double last_frame_s = static_cast<double>(frame_count_ - 1) / cfg.fps;
  if (cfg.scene.remove_after_pass > 0) {
    const double t = removal_after_pass(trajectory_, cfg.scene.remove_after_pass);
    // config() then names the time alone, so a Simulation made from it is the same one.
    cfg_.scene.remove_at_s = t;
    cfg_.scene.remove_after_pass = 0;
    scene_.set_removed_at_s(t);
  }
  // A removal no frame sees would leave truth (the scene at the end) and images disagreeing.
  if (!cfg_.scene.remove.empty() && cfg_.scene.remove_at_s > last_frame_s)
    throw std::invalid_argument(
        "sim.scene.remove_at_s = " + std::to_string(cfg_.scene.remove_at_s) +
        " s is after the scan's last frame (" + std::to_string(last_frame_s) + " s)");
  // A late-stamped frame (capture latency) still finds poses around its stamp.
  const double last_stamp_s = last_frame_s + std::max(0.0, cfg.video_delay_s);
  pose_count_ = static_cast<std::uint64_t>(
                    std::floor((last_stamp_s + cfg.pose_tail_s) * cfg.pose_rate_hz + 1e-9)) +
                1;

  // Dropped frames: a Gilbert chain, each step drawn from a hash of (seed, frame), so the same
  // seed loses the same frames.
  const SimFrameDropConfig& d = cfg.frame_drops;
  if (d.probability > 0) {
    constexpr std::uint64_t kStream = 0x64726f70;  // "drop"
    dropped_.assign(frame_count_, 0);
    const double stay = 1.0 - 1.0 / d.burst_mean;
    bool in_burst = false;
    for (std::uint64_t k = 1; k < frame_count_; ++k) {  // frame 0 always arrives
      const double u = sim_random::uniform(sim_random::hash(cfg.seed, kStream, k));
      in_burst = in_burst ? u < stay : u < d.probability;
      dropped_[k] = in_burst;
      frames_dropped_ += in_burst;
    }
  }

  // Screen-grab faults: per frame, one draw decides duplicated / torn / neither, a second the
  // tear line (anywhere in the middle 80 % of the rows, where a tear shows).
  const SimGrabConfig& g = cfg.grab;
  if (g.torn_probability > 0 || g.duplicate_probability > 0) {
    constexpr std::uint64_t kStream = 0x67726162;  // "grab"
    grab_fault_.assign(frame_count_, 0);
    tear_row_.assign(frame_count_, 0);
    const int h = cfg.fan.image_height;
    for (std::uint64_t k = 1; k < frame_count_; ++k) {  // frame 0 has no predecessor
      const double u = sim_random::uniform(sim_random::hash(cfg.seed, kStream, k, 0));
      if (u < g.duplicate_probability) {
        grab_fault_[k] = kDuplicated;
        ++frames_duplicated_;
      } else if (u < g.duplicate_probability + g.torn_probability) {
        grab_fault_[k] = kTorn;
        const double v = sim_random::uniform(sim_random::hash(cfg.seed, kStream, k, 1));
        tear_row_[k] = static_cast<std::uint16_t>(
            std::clamp(static_cast<int>(std::lround(h * (0.1 + 0.8 * v))), 1, std::max(1, h - 1)));
        ++frames_torn_;
      }
    }
  }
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
