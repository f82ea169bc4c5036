// malloc / calloc / realloc / aligned allocation and every operator new go through here.
// glibc lets an executable define malloc & co. and forwards its own internals to
// __libc_malloc, so everything (Eigen, OpenCV, libstdc++) is seen.
#include "tests/alloc/counting_allocator.h"

#include <cerrno>
#include <cstdlib>
#include <new>

#include "pipeline/runtime/alloc_probe.h"

extern "C" {
void* __libc_malloc(std::size_t);
void* __libc_calloc(std::size_t, std::size_t);
void* __libc_realloc(void*, std::size_t);
void* __libc_memalign(std::size_t, std::size_t);
void __libc_free(void*);
}

namespace echosight::test {
std::atomic<std::uint64_t> g_steady_allocations{0};
std::atomic<std::uint64_t> g_all_allocations{0};
std::atomic<std::uint64_t> g_steady_cxx_new{0};
std::atomic<std::uint64_t> g_largest_allocation{0};
}  // namespace echosight::test

namespace {
inline void note(std::size_t n) noexcept {
  auto& largest = echosight::test::g_largest_allocation;
  for (std::uint64_t seen = largest.load(std::memory_order_relaxed);
       n > seen && !largest.compare_exchange_weak(seen, n, std::memory_order_relaxed);) {
  }
  echosight::test::g_all_allocations.fetch_add(1, std::memory_order_relaxed);
  if (echosight::alloc_probe::tls_steady_stage)
    echosight::test::g_steady_allocations.fetch_add(1, std::memory_order_relaxed);
}
inline void note_new() noexcept {
  if (echosight::alloc_probe::tls_steady_stage)
    echosight::test::g_steady_cxx_new.fetch_add(1, std::memory_order_relaxed);
}
}  // namespace

extern "C" {
void* malloc(std::size_t n) {
  note(n);
  return __libc_malloc(n);
}
void* calloc(std::size_t a, std::size_t b) {
  note(a * b);
  return __libc_calloc(a, b);
}
void* realloc(void* p, std::size_t n) {
  note(n);
  return __libc_realloc(p, n);
}
void free(void* p) { __libc_free(p); }
int posix_memalign(void** out, std::size_t align, std::size_t n) {
  note(n);
  void* p = __libc_memalign(align, n);
  if (!p) return ENOMEM;
  *out = p;
  return 0;
}
void* aligned_alloc(std::size_t align, std::size_t n) {
  note(n);
  return __libc_memalign(align, n);
}
void* memalign(std::size_t align, std::size_t n) {
  note(n);
  return __libc_memalign(align, n);
}
}

void* operator new(std::size_t n) {
  note_new();
  void* p = malloc(n ? n : 1);
  if (!p) throw std::bad_alloc();
  return p;
}
void* operator new[](std::size_t n) { return operator new(n); }
void* operator new(std::size_t n, const std::nothrow_t&) noexcept {
  note_new();
  return malloc(n ? n : 1);
}
void* operator new[](std::size_t n, const std::nothrow_t&) noexcept {
  note_new();
  return malloc(n ? n : 1);
}
void* operator new(std::size_t n, std::align_val_t a) {
  note_new();
  void* p = nullptr;
  if (posix_memalign(&p, static_cast<std::size_t>(a), n ? n : 1) != 0) throw std::bad_alloc();
  return p;
}
void* operator new[](std::size_t n, std::align_val_t a) { return operator new(n, a); }
void operator delete(void* p) noexcept { free(p); }
void operator delete[](void* p) noexcept { free(p); }
void operator delete(void* p, std::size_t) noexcept { free(p); }
void operator delete[](void* p, std::size_t) noexcept { free(p); }
void operator delete(void* p, std::align_val_t) noexcept { free(p); }
void operator delete[](void* p, std::align_val_t) noexcept { free(p); }
void operator delete(void* p, std::size_t, std::align_val_t) noexcept { free(p); }
void operator delete[](void* p, std::size_t, std::align_val_t) noexcept { free(p); }
