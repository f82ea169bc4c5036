// The trainers' malloc settings (inference/training/malloc_tuning.h): a block of a few MiB
// comes from the heap, not from a fresh mapping, and its memory stays with the process after it
// is freed, ready for the next batch.
#include "inference/training/malloc_tuning.h"

#include <gtest/gtest.h>
#include <malloc.h>

#include <cstring>

namespace {
void* volatile escaped_block;  // so that the compiler cannot drop the malloc / free pair
}  // namespace

TEST(MallocTuning, FreedBlocksOfAFewMebibytesStayMappedForReuse) {
  echosight::training::keep_freed_memory_for_reuse();
  const std::size_t mapped_before = mallinfo2().hblks;
  constexpr std::size_t kBlock = 8u << 20;  // one batch's activations are about this size
  void* p = std::malloc(kBlock);
  ASSERT_NE(p, nullptr);
  escaped_block = p;
  std::memset(p, 1, kBlock);
  // glibc's default would have mapped it (anything above 128 KiB): hblks counts such blocks.
  EXPECT_EQ(mallinfo2().hblks, mapped_before);
  std::free(p);
  // Not trimmed: the freed block is still the process's, as free heap.
  EXPECT_GE(mallinfo2().fordblks, kBlock);
}
