#include "pipeline/runtime/thread_spec.h"

#include <malloc.h>
#include <pthread.h>
#include <sched.h>
#include <sys/mman.h>
#include <sys/resource.h>
#include <sys/syscall.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>

namespace echosight {

ThreadApplyResult apply_to_current_thread(const ThreadSpec& spec) {
  ThreadApplyResult r;
  const std::string short_name = spec.name.substr(0, 15);
  pthread_setname_np(pthread_self(), short_name.c_str());

  if (spec.core >= 0) {
    const long ncpu = sysconf(_SC_NPROCESSORS_ONLN);
    if (spec.core >= ncpu) {
      r.warning += "core " + std::to_string(spec.core) + " does not exist (" +
                   std::to_string(ncpu) + " online); ";
    } else {
      cpu_set_t set;
      CPU_ZERO(&set);
      CPU_SET(spec.core, &set);
      const int rc = pthread_setaffinity_np(pthread_self(), sizeof(set), &set);
      if (rc == 0) {
        r.pinned = true;
      } else {
        r.warning += std::string("pin to core ") + std::to_string(spec.core) + ": " +
                     std::strerror(rc) + "; ";
      }
    }
  } else {
    r.pinned = true;  // nothing asked
  }

  if (spec.realtime) {
    sched_param sp{};
    sp.sched_priority = spec.priority;
    const int rc = pthread_setschedparam(pthread_self(), SCHED_FIFO, &sp);
    if (rc == 0) {
      r.realtime = true;
    } else {
      r.warning += std::string("SCHED_FIFO priority ") + std::to_string(spec.priority) + ": " +
                   std::strerror(rc) + " (needs CAP_SYS_NICE or LimitRTPRIO); ";
    }
  }
  // setpriority on a thread id sets that thread's nice value alone (Linux: nice is per thread).
  if (!r.realtime && spec.nice != 0) {
    const auto tid = static_cast<id_t>(syscall(SYS_gettid));
    if (setpriority(PRIO_PROCESS, tid, spec.nice) != 0)
      r.warning += std::string("nice ") + std::to_string(spec.nice) + ": " + std::strerror(errno) +
                   " (a negative nice needs CAP_SYS_NICE); ";
  }
  if (!r.warning.empty()) r.warning.resize(r.warning.size() - 2);
  return r;
}

void configure_allocator_for_realtime(double heap_reserve_mib) {
  // Freed memory stays in the arenas for reuse, large chunks come from them too, and every
  // thread shares one arena (the usual real-time Linux set-up alongside mlockall; glibc manual,
  // "Malloc Tunable Parameters"). With pages locked, glibc returning memory (trimming an arena's
  // top, unmapping a large chunk) and taking it back later only moves the resident set, each new
  // chunk faulted in and locked afresh; unlocked, it costs page faults on the way back. With an
  // arena per thread, memory one thread freed cannot serve another's transient peak (Cyclone's
  // ~1.2 MB scene sample on a retransmit thread), so the arenas' sum creeps up. The threads that
  // allocate in steady state (grabber decode, DDS, segmentation output) share its lock; the
  // stage threads never take it (NoAllocation.*). The resident set then stops at one arena's
  // high-water mark (docs/hil-soak.md, RSS), and the pad keeps that mark ahead of transient
  // peaks: a peak that needs the heap to grow then finds the room already there, instead of
  // growing it a little at some random later moment of a day-long run.
  ::mallopt(M_TOP_PAD, static_cast<int>(heap_reserve_mib * 1024 * 1024));
  ::mallopt(M_TRIM_THRESHOLD, -1);
  ::mallopt(M_MMAP_MAX, 0);
  ::mallopt(M_ARENA_MAX, 1);
}

std::string lock_memory() {
  if (mlockall(MCL_CURRENT | MCL_FUTURE) == 0) return {};
  return std::string("mlockall: ") + std::strerror(errno) + " (needs CAP_IPC_LOCK or LimitMEMLOCK)";
}

}  // namespace echosight
