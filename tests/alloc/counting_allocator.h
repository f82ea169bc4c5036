#pragma once
// Counts heap allocations made on stage threads once they are past warm-up
// (echosight::alloc_probe::tls_steady_stage), by interposing malloc and operator new.
#include <atomic>
#include <cstdint>

namespace echosight::test {
extern std::atomic<std::uint64_t> g_steady_allocations;
extern std::atomic<std::uint64_t> g_all_allocations;
// The part of g_steady_allocations that came through operator new: C++ code. Lets a test tell
// our code's allocations from a C library's (Cyclone DDS allocates with malloc).
extern std::atomic<std::uint64_t> g_steady_cxx_new;
// The largest single allocation (bytes) of any thread since the last reset (store 0): what a
// reader asked for at once (tests/alloc/bounded_reads_test.cpp).
extern std::atomic<std::uint64_t> g_largest_allocation;
}  // namespace echosight::test
