#pragma once
// ProcessMemory: the daemon's memory as an operator watching a day-long survey wants it (status
// topic counters process.*, docs/dds.md): resident set from /proc/self/statm, and the C heap's
// bytes in use and held free (glibc mallinfo2, all arenas). Heap in use that stays flat while
// RSS rises means the allocator's free lists grew (fragmentation), not a leak.
// Main thread only: it reads a /proc file and walks the malloc arenas (takes their locks).
#include <cstdint>

namespace echosight {

struct ProcessMemory {
  std::uint64_t rss_kib = 0;
  std::uint64_t heap_in_use_kib = 0;  // allocated chunks, arenas and mmapped (uordblks + hblkhd)
  std::uint64_t heap_free_kib = 0;    // free chunks the allocator holds (fordblks)
};

ProcessMemory sample_process_memory() noexcept;

}  // namespace echosight
