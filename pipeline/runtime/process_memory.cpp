#include "pipeline/runtime/process_memory.h"

#include <fcntl.h>
#include <malloc.h>
#include <unistd.h>

#include <cstdio>

namespace echosight {

ProcessMemory sample_process_memory() noexcept {
  ProcessMemory m;
  const int fd = ::open("/proc/self/statm", O_RDONLY | O_CLOEXEC);
  if (fd >= 0) {
    char buf[128];
    const ssize_t n = ::read(fd, buf, sizeof buf - 1);
    ::close(fd);
    unsigned long long size = 0, resident = 0;
    if (n > 0) {
      buf[n] = '\0';
      if (std::sscanf(buf, "%llu %llu", &size, &resident) == 2)
        m.rss_kib = resident * static_cast<unsigned long long>(::sysconf(_SC_PAGESIZE)) / 1024;
    }
  }
#if defined(__GLIBC__) && (__GLIBC__ > 2 || (__GLIBC__ == 2 && __GLIBC_MINOR__ >= 33))
  const struct mallinfo2 mi = ::mallinfo2();
  m.heap_in_use_kib = (mi.uordblks + mi.hblkhd) / 1024;
  m.heap_free_kib = mi.fordblks / 1024;
#endif
  return m;
}

}  // namespace echosight
