// The simulator's render() with the water column on (issue 22: particles, bubbles, fish)
// allocates nothing: the counting allocator counts this thread's allocations while the stage
// flag is raised, as it does on a stage thread past warm-up.
#include <gtest/gtest.h>

#include <cstdint>
#include <vector>

#include "pipeline/runtime/alloc_probe.h"
#include "pipeline/sim/fan_renderer.h"
#include "pipeline/sim/simulation.h"
#include "tests/alloc/counting_allocator.h"

using namespace echosight;
using echosight::test::g_steady_allocations;

TEST(NoAllocation, SimRenderWithTheWaterColumnAllocatesNothing) {
  SimConfig c = quick_sim_config();
  c.water.particles_per_litre = 4000;
  c.water.bubbles_per_litre = 150;
  c.water.fish = 2;
  const auto sim = Simulation::create(c);
  FanRenderer r(sim);
  std::vector<std::uint8_t> img(static_cast<std::size_t>(r.width()) * r.height());
  int particles = 0;
  const std::uint64_t before = g_steady_allocations.load();
  alloc_probe::tls_steady_stage = true;
  for (std::uint64_t k = 0; k < sim->frame_count(); k += 7) {
    r.render(seconds_from_ns(sim->frame_time_ns(k)), k, img.data());
    particles += r.water_echo_count();
  }
  alloc_probe::tls_steady_stage = false;
  EXPECT_EQ(g_steady_allocations.load() - before, 0u);
  EXPECT_GT(particles, 100) << "the water column was drawn";
}
