// configure_allocator_for_realtime (runtime/thread_spec.h): with memory locked, freed memory must
// stay in the heap for reuse (no trimming, no mmap'd chunks) and each heap growth must leave the
// configured reserve free, so that transient peaks later in a run do not grow the resident set.
// Checked in a forked child: the settings are process-wide and must not reach the other tests.
#include <gtest/gtest.h>
#include <malloc.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdlib>
#include <cstring>

#include "pipeline/runtime/thread_spec.h"

using namespace echosight;

TEST(AllocatorForRealtime, FreedMemoryStaysInTheHeapAndTheReserveIsKeptAhead) {
  if (ECHOSIGHT_SANITIZER_RUN) GTEST_SKIP() << "the sanitizer's allocator replaces glibc malloc";
  const pid_t pid = ::fork();
  ASSERT_GE(pid, 0);
  if (pid == 0) {
    configure_allocator_for_realtime(8);
    constexpr std::size_t kBlock = 64u << 20, kReserve = 8u << 20;
    const struct mallinfo2 before = ::mallinfo2();
    void* p = std::malloc(kBlock);
    if (!p) ::_exit(64);
    std::memset(p, 1, kBlock);
    const struct mallinfo2 held = ::mallinfo2();
    std::free(p);
    const struct mallinfo2 after = ::mallinfo2();
    int rc = 0;
    if (held.hblkhd != before.hblkhd) rc |= 1;  // a large block came from mmap
    if (held.fordblks < kReserve) rc |= 2;      // the growth left no reserve
    if (after.arena < held.arena) rc |= 4;      // the heap was trimmed on free
    if (after.fordblks < kBlock) rc |= 8;       // the freed block left the heap
    ::_exit(rc);
  }
  int status = 0;
  ASSERT_EQ(::waitpid(pid, &status, 0), pid);
  ASSERT_TRUE(WIFEXITED(status));
  const int rc = WEXITSTATUS(status);
  EXPECT_EQ(rc & 1, 0) << "64 MB came from mmap (M_MMAP_MAX 0 should keep it in the heap)";
  EXPECT_EQ(rc & 2, 0) << "the heap grew without the 8 MiB reserve (M_TOP_PAD)";
  EXPECT_EQ(rc & 4, 0) << "free trimmed the heap (M_TRIM_THRESHOLD -1 should keep it)";
  EXPECT_EQ(rc & 8, 0) << "the freed block is not free in the heap";
  EXPECT_NE(rc, 64) << "malloc failed in the child";
}
