#include "runtime/thread_spec.h"

#include <pthread.h>
#include <sched.h>
#include <sys/mman.h>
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
  if (!r.warning.empty()) r.warning.resize(r.warning.size() - 2);
  return r;
}

std::string lock_memory() {
  if (mlockall(MCL_CURRENT | MCL_FUTURE) == 0) return {};
  return std::string("mlockall: ") + std::strerror(errno) + " (needs CAP_IPC_LOCK or LimitMEMLOCK)";
}

}  // namespace echosight
