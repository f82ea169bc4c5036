#pragma once
// ThreadSpec: one row of the table of pinned threads (config [threads.<stage>]).
// apply_to_current_thread() is called once by each stage thread before its loop; it checks every
// affinity / scheduling call and returns what failed instead of failing the run, so the
// daemon can print one clear warning and carry on with the fallback (unpinned / SCHED_OTHER).
#include <string>

namespace echosight {

struct ThreadSpec {
  std::string name;      // thread name (15 chars shown by ps/top)
  int core = -1;         // CPU to pin to; -1 = any
  bool realtime = true;  // SCHED_FIFO when permitted, else SCHED_OTHER
  int priority = 50;     // SCHED_FIFO priority 1..99 (higher runs first)
  int nice = 0;          // SCHED_OTHER threads (or a refused SCHED_FIFO): -20..19, 19 yields most
};

struct ThreadApplyResult {
  bool pinned = false;
  bool realtime = false;
  std::string warning;  // empty when everything asked for was granted
};

ThreadApplyResult apply_to_current_thread(const ThreadSpec& spec);

// Malloc for a process that locks its memory: no trimming, no mmap'd chunks, one arena (freed
// memory stays for reuse by any thread), and each heap growth padded by heap_reserve_mib. Call
// before any other thread starts (arenas are made per thread on first use).
void configure_allocator_for_realtime(double heap_reserve_mib);

// mlockall(MCL_CURRENT | MCL_FUTURE): keeps the pipeline's pages resident so a page fault never
// stalls a stage. Returns an empty string or why it was not permitted.
std::string lock_memory();

}  // namespace echosight
