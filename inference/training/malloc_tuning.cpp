#include "inference/training/malloc_tuning.h"

#include <malloc.h>

namespace echosight::training {

void keep_freed_memory_for_reuse() noexcept {
  mallopt(M_MMAP_THRESHOLD, 32 << 20);
  mallopt(M_TRIM_THRESHOLD, 1 << 30);
  mallopt(M_TOP_PAD, 256 << 20);
}

}  // namespace echosight::training
