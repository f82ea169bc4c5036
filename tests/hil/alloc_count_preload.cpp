// libechosight_alloc_count.so: LD_PRELOAD into echosightd by the soak harness to count heap
// allocations per thread after a warm-up, the soak's check of "no allocation in the steady-state
// stages" on the deployed path (tests/alloc proves it per stage in-process on the simulator
// path). Interposes malloc, calloc, realloc, aligned_alloc, posix_memalign and memalign
// (operator new goes through malloc in libstdc++). Each thread, once the warm-up
// (ECHOSIGHT_ALLOC_WARMUP_S, default 20 s after load) is over, takes a slot and counts there;
// the slot keeps the thread's name (pthread_setname_np: the stage threads are es-*). At exit the
// slots are written to ECHOSIGHT_ALLOC_REPORT as "name count bytes" lines, after a
// "# counted_s S" line (how long the count ran: 0 when the process ended within the warm-up,
// so that an empty report is not mistaken for zero allocations), every
// ECHOSIGHT_ALLOC_DUMP_S seconds (default 5) and at exit: a process killed with SIGKILL leaves
// its counts up to its last dump.
#include <dlfcn.h>
#include <pthread.h>
#include <time.h>
#include <unistd.h>

#include <atomic>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>

namespace {

using MallocFn = void* (*)(std::size_t);
using CallocFn = void* (*)(std::size_t, std::size_t);
using ReallocFn = void* (*)(void*, std::size_t);
using AlignedFn = void* (*)(std::size_t, std::size_t);
using PosixMemalignFn = int (*)(void**, std::size_t, std::size_t);

MallocFn real_malloc = nullptr;
CallocFn real_calloc = nullptr;
ReallocFn real_realloc = nullptr;
AlignedFn real_aligned_alloc = nullptr, real_memalign = nullptr;
PosixMemalignFn real_posix_memalign = nullptr;

// dlsym may calloc before real_calloc is known: serve it from a static buffer.
alignas(16) char bootstrap[4096];
std::size_t bootstrap_used = 0;

struct Slot {
  std::atomic<long> tid{0};
  char name[16];
  std::atomic<std::uint64_t> count{0}, bytes{0};
};
constexpr int kSlots = 128;
Slot slots[kSlots];
std::atomic<int> used_slots{0};
std::atomic<bool> counting{false};
double warmup_s = 20;
std::int64_t t_load_ns = 0;
thread_local Slot* my_slot = nullptr;
thread_local bool in_hook = false;

std::int64_t now_ns() {
  timespec t{};
  clock_gettime(CLOCK_MONOTONIC, &t);
  return static_cast<std::int64_t>(t.tv_sec) * 1000000000LL + t.tv_nsec;
}

void resolve() {
  real_malloc = reinterpret_cast<MallocFn>(dlsym(RTLD_NEXT, "malloc"));
  real_calloc = reinterpret_cast<CallocFn>(dlsym(RTLD_NEXT, "calloc"));
  real_realloc = reinterpret_cast<ReallocFn>(dlsym(RTLD_NEXT, "realloc"));
  real_aligned_alloc = reinterpret_cast<AlignedFn>(dlsym(RTLD_NEXT, "aligned_alloc"));
  real_memalign = reinterpret_cast<AlignedFn>(dlsym(RTLD_NEXT, "memalign"));
  real_posix_memalign = reinterpret_cast<PosixMemalignFn>(dlsym(RTLD_NEXT, "posix_memalign"));
}

void count(std::size_t n) {
  if (in_hook) return;
  if (!counting.load(std::memory_order_relaxed)) {
    if (t_load_ns == 0 || now_ns() - t_load_ns < static_cast<std::int64_t>(warmup_s * 1e9)) return;
    counting.store(true, std::memory_order_relaxed);
  }
  in_hook = true;
  if (!my_slot) {
    const int i = used_slots.fetch_add(1);
    if (i < kSlots) {
      my_slot = &slots[i];
      my_slot->tid = static_cast<long>(gettid());
      pthread_getname_np(pthread_self(), my_slot->name, sizeof my_slot->name);
    }
  }
  if (my_slot) {
    // Names are set once a stage thread starts; refresh it cheaply now and then.
    if ((my_slot->count.fetch_add(1, std::memory_order_relaxed) & 1023) == 0)
      pthread_getname_np(pthread_self(), my_slot->name, sizeof my_slot->name);
    my_slot->bytes.fetch_add(n, std::memory_order_relaxed);
  }
  in_hook = false;
}

// "name count bytes" lines after a "# counted_s S" line, written whole to path.tmp and renamed
// over path, so a reader (or a SIGKILL mid-write) never sees half a report.
void write_report(const char* path) {
  char tmp[4096];
  if (std::snprintf(tmp, sizeof tmp, "%s.tmp", path) >= static_cast<int>(sizeof tmp)) return;
  if (std::FILE* f = std::fopen(tmp, "w")) {
    const double counted_s = static_cast<double>(now_ns() - t_load_ns) * 1e-9 - warmup_s;
    std::fprintf(f, "# thread allocations bytes (after %.0f s of warm-up)\n", warmup_s);
    std::fprintf(f, "# counted_s %.1f\n", counted_s > 0 ? counted_s : 0.0);
    const int n = std::min(used_slots.load(), kSlots);
    for (int i = 0; i < n; ++i)
      std::fprintf(f, "%s %llu %llu\n", slots[i].name[0] ? slots[i].name : "?",
                   static_cast<unsigned long long>(slots[i].count.load()),
                   static_cast<unsigned long long>(slots[i].bytes.load()));
    if (std::fclose(f) == 0) std::rename(tmp, path);
  }
}

// Rewrites the report every ECHOSIGHT_ALLOC_DUMP_S (default 5 s), so a process that is
// SIGKILLed (the soak kills the daemon once) still leaves its counts up to its last seconds.
void* dump_loop(void* arg) {
  in_hook = true;  // this thread's own allocations (stdio) are not the daemon's
  pthread_setname_np(pthread_self(), "alloc-count");
  const char* path = static_cast<const char*>(arg);
  double period_s = 5;
  if (const char* d = std::getenv("ECHOSIGHT_ALLOC_DUMP_S")) period_s = std::atof(d);
  if (!(period_s > 0)) return nullptr;
  const timespec ts{
      static_cast<time_t>(period_s),
      static_cast<long>((period_s - static_cast<double>(static_cast<time_t>(period_s))) * 1e9)};
  for (;;) {
    nanosleep(&ts, nullptr);
    write_report(path);
  }
  return nullptr;
}

__attribute__((constructor)) void on_load() {
  resolve();
  if (const char* w = std::getenv("ECHOSIGHT_ALLOC_WARMUP_S")) warmup_s = std::atof(w);
  t_load_ns = now_ns();
  if (const char* path = std::getenv("ECHOSIGHT_ALLOC_REPORT")) {
    pthread_t t;
    if (pthread_create(&t, nullptr, dump_loop, const_cast<char*>(path)) == 0) pthread_detach(t);
  }
}

__attribute__((destructor)) void on_unload() {
  const char* path = std::getenv("ECHOSIGHT_ALLOC_REPORT");
  if (!path) return;
  in_hook = true;
  write_report(path);
}

}  // namespace

extern "C" {

void* malloc(std::size_t n) {
  if (!real_malloc) resolve();
  count(n);
  return real_malloc(n);
}

void* calloc(std::size_t a, std::size_t b) {
  if (!real_calloc) {
    // Called by dlsym while resolving: a static buffer (never freed; free ignores it).
    const std::size_t n = (a * b + 15) & ~static_cast<std::size_t>(15);
    if (bootstrap_used + n > sizeof bootstrap) return nullptr;
    void* p = bootstrap + bootstrap_used;
    bootstrap_used += n;
    std::memset(p, 0, n);
    return p;
  }
  count(a * b);
  return real_calloc(a, b);
}

void* realloc(void* p, std::size_t n) {
  if (!real_realloc) resolve();
  count(n);
  return real_realloc(p, n);
}

void* aligned_alloc(std::size_t al, std::size_t n) {
  if (!real_aligned_alloc) resolve();
  count(n);
  return real_aligned_alloc(al, n);
}

void* memalign(std::size_t al, std::size_t n) {
  if (!real_memalign) resolve();
  count(n);
  return real_memalign(al, n);
}

int posix_memalign(void** out, std::size_t al, std::size_t n) {
  if (!real_posix_memalign) resolve();
  count(n);
  return real_posix_memalign(out, al, n);
}

void free(void* p) {
  static void (*real_free)(void*) = reinterpret_cast<void (*)(void*)>(dlsym(RTLD_NEXT, "free"));
  if (p >= static_cast<void*>(bootstrap) && p < static_cast<void*>(bootstrap + sizeof bootstrap))
    return;
  real_free(p);
}

}  // extern "C"
