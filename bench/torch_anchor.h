#pragma once
// The libtorch anchors' conditions: their thread count and their allocator.
//
// Threads. Debian's libtorch runs its CPU convolutions' GEMMs in
// OpenBLAS, whose own thread pool (OPENBLAS_NUM_THREADS, default: every core) at::set_num_threads
// does not govern: without this, a "1 thread" anchor ran its GEMMs on both cores whenever the
// other one was idle (PointNet cpu preset: 8.4 ms wall against 15.6 ms single-threaded, measured
// 2026-12-18), and an anchor's time depended on what else the machine did. OpenBLAS is looked
// up at run time, so a libtorch on another BLAS still builds and runs (and says so).
//
// Allocator. libtorch allocates every layer's output per call; a PointNet activation is 2 MB
// (1024 x 512 floats), above glibc's mmap threshold until the threshold has adapted, so each call
// could map fresh pages and fault them in. That made the anchor bimodal from run to run on one
// core (PointNet cpu preset: 8.4 ms or 16-18 ms; paper widths 28 or 41-52 ms, process CPU time
// equal to wall time in both), and the slow mode is not libtorch's speed but glibc's. Fixed
// thresholds keep those blocks on the heap: the anchor at its best, every run.
#include <dlfcn.h>
#include <malloc.h>
#include <torch/torch.h>

#include <cstdlib>

namespace echosight::bench {

// at::set_num_threads(n) and, where OpenBLAS is loaded, openblas_set_num_threads(n); true when
// OpenBLAS was found and set.
inline bool set_torch_threads(int n) {
  torch::set_num_threads(n);
  using SetThreads = void (*)(int);
  const auto openblas =
      reinterpret_cast<SetThreads>(::dlsym(RTLD_DEFAULT, "openblas_set_num_threads"));
  if (openblas) openblas(n);
  return openblas != nullptr;
}

// Call first in main, before anything allocates: mmap only above 256 MiB, trim above 512 MiB.
// ECHOSIGHT_BENCH_DEFAULT_MALLOC=1 leaves glibc's defaults (how the figures before 2026-12-18
// were measured).
inline void keep_torch_allocations_on_the_heap() {
  if (const char* e = std::getenv("ECHOSIGHT_BENCH_DEFAULT_MALLOC"); e && *e == '1') return;
  mallopt(M_MMAP_THRESHOLD, 256 << 20);
  mallopt(M_TRIM_THRESHOLD, 512 << 20);
}

}  // namespace echosight::bench
