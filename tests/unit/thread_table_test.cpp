// The thread table: every thread the daemon starts is a row looked up by name, the default
// placement keeps the budgeted worker and DDS off the acquisition stages' core, and a row's
// nice value reaches its thread.
#include <gtest/gtest.h>
#include <sys/resource.h>
#include <sys/syscall.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <set>
#include <thread>

#include "pipeline/config/config.h"
#include "pipeline/runtime/thread_spec.h"

using namespace echosight;

namespace {

ConfigResult load_thread_toml(const std::string& name, const std::string& text) {
  const std::string p = (std::filesystem::temp_directory_path() / name).string();
  std::ofstream(p) << text;
  return load_config(p);
}

}  // namespace

TEST(ThreadTable, EveryThreadIsARowAndTheWorkerAndDdsStayOffTheStagesCore) {
  const Config c;
  ASSERT_EQ(c.threads.size(), kThreadNames.size());
  for (const std::string& n : kThreadNames) EXPECT_NO_THROW((void)c.thread(n)) << n;
  EXPECT_THROW((void)c.thread("no_such_thread"), std::out_of_range);
  std::set<int> stage_cores;
  for (const char* n :
       {"pose_reader", "synchronizer", "echo_filter", "back_projector", "voxel_hash"})
    stage_cores.insert(c.thread(n).core);
  for (const char* n : {"dds_publisher", "segmentation", "grabber"})
    EXPECT_EQ(stage_cores.count(c.thread(n).core), 0u) << n << " shares the stages' core";
  // The publisher preempts the worker, and every acquisition stage preempts the publisher.
  EXPECT_TRUE(c.thread("dds_publisher").realtime);
  EXPECT_FALSE(c.thread("segmentation").realtime);
  EXPECT_EQ(c.thread("segmentation").nice, 19);
  for (const std::string& n : kStageThreadNames)
    EXPECT_GT(c.thread(n).priority, c.thread("dds_publisher").priority) << n;
}

TEST(ThreadTable, RowsAreReadByNameAndABadNiceIsNamed) {
  const ConfigResult ok = load_thread_toml("es_threads_ok.toml",
                                           "[threads.segmentation]\ncore = 0\nnice = 5\n"
                                           "[threads.dds_publisher]\nrealtime = false\n");
  ASSERT_TRUE(ok.errors.empty()) << ok.errors[0];
  EXPECT_EQ(ok.config.thread("segmentation").core, 0);
  EXPECT_EQ(ok.config.thread("segmentation").nice, 5);
  EXPECT_FALSE(ok.config.thread("dds_publisher").realtime);
  const ConfigResult bad =
      load_thread_toml("es_threads_bad.toml", "[threads.segmentation]\nnice = 30\n");
  ASSERT_EQ(bad.errors.size(), 1u);
  EXPECT_NE(bad.errors[0].find("threads.segmentation.nice"), std::string::npos) << bad.errors[0];
}

TEST(ThreadTable, TheRowsNiceValueReachesItsThreadAlone) {
  const int main_nice = getpriority(PRIO_PROCESS, static_cast<id_t>(syscall(SYS_gettid)));
  int seen = -100;
  ThreadApplyResult applied;
  std::thread t([&] {
    applied = apply_to_current_thread(ThreadSpec{"es-nice-test", -1, false, 1, 7});
    seen = getpriority(PRIO_PROCESS, static_cast<id_t>(syscall(SYS_gettid)));
  });
  t.join();
  EXPECT_TRUE(applied.warning.empty()) << applied.warning;
  EXPECT_EQ(seen, 7);
  EXPECT_EQ(getpriority(PRIO_PROCESS, static_cast<id_t>(syscall(SYS_gettid))), main_nice)
      << "only the thread's own nice changes";
}
