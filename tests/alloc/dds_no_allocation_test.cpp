// The publisher stage's allocation claim (pipeline/dds/dds_publisher_stage.h): after warm-up our
// side of it allocates nothing; Cyclone's dds_write does (a serialised copy of each sample and
// its history entry), which the C API gives no way around for sequence types. Cyclone is C and
// allocates with malloc, our code is C++ and would allocate through operator new, so the
// counting allocator tells them apart: over a whole simulated scan with DDS on, operator new on
// a stage thread in steady state must be zero, while the malloc count shows the probe does see
// the publisher thread (Cyclone's allocations, reported per published sample).
#include <gtest/gtest.h>

#include <cstdio>
#include <cstdlib>
#include <thread>

#include "pipeline/apps/dds_output.h"
#include "pipeline/apps/source_factory.h"
#include "pipeline/config/config.h"
#include "pipeline/graph/pipeline.h"
#include "tests/alloc/counting_allocator.h"

using namespace echosight;
using echosight::test::g_steady_allocations;
using echosight::test::g_steady_cxx_new;

TEST(NoAllocation, DdsPublisherOwnCodeAllocatesNothingInSteadyState) {
  setenv("CYCLONEDDS_URI", "file://" ECHOSIGHT_DDS_PROFILE, 1);
  ConfigResult cr = load_config("");
  ASSERT_TRUE(cr.errors.empty());
  Config cfg = cr.config;
  cfg.sim = quick_sim_config();
  cfg.run.realtime_playback = false;
  cfg.dds.enabled = true;
  cfg.dds.domain_id = 27;
  cfg.dds.scene_rate_hz = 20;  // several scenes and statuses within the quick scan
  cfg.dds.status_rate_hz = 20;
  Sources src = make_sources(cfg);
  // Paced at the scanner's rate so the publisher keeps up and publishes batches, scenes and
  // statuses all through the scan.
  Pipeline p(cfg, std::move(src.frames), std::move(src.poses), /*pace=*/true, /*realtime=*/false);
  dds::DdsOutput out(cfg, &p);
  const std::uint64_t all_before = g_steady_allocations.load();
  const std::uint64_t new_before = g_steady_cxx_new.load();
  p.start();
  while (!p.finished()) {  // as echosightd's main loop: the status samples the publisher sends
    p.publish_status();
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  p.publish_status();
  p.join();
  const std::uint64_t cxx = g_steady_cxx_new.load() - new_before;
  const std::uint64_t all = g_steady_allocations.load() - all_before;
  const auto& pub = out.publisher();
  const std::uint64_t samples =
      pub.batches_published() + pub.scenes_published() + pub.status_published();
  std::printf(
      "[ dds alloc ] published %llu batches, %llu scenes, %llu statuses; steady-state stage "
      "threads: %llu operator new (ours), %llu malloc in all (Cyclone's dds_write: %.1f a "
      "sample)\n",
      static_cast<unsigned long long>(pub.batches_published()),
      static_cast<unsigned long long>(pub.scenes_published()),
      static_cast<unsigned long long>(pub.status_published()), static_cast<unsigned long long>(cxx),
      static_cast<unsigned long long>(all),
      samples ? static_cast<double>(all - cxx) / static_cast<double>(samples) : 0.0);
  ASSERT_GT(pub.batches_published(), 100u) << "the scan must run long enough to be in steady state";
  EXPECT_GT(pub.scenes_published(), 1u);
  EXPECT_GT(pub.status_published(), 1u);
  EXPECT_EQ(cxx, 0u) << "operator new on a stage thread after warm-up (the publisher's own code)";
  EXPECT_GT(all, samples / 2) << "the probe does not see Cyclone's allocations on the publisher "
                                 "thread, so it would not see ours either";
}
