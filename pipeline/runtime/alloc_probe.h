#pragma once
// A flag the stage runner raises on a stage thread once it is past warm-up. The no-allocation
// test links a malloc / operator new hook that counts allocations made while it is set; the
// production build never reads it, so it costs one thread-local store per thread.
namespace echosight::alloc_probe {
extern thread_local bool tls_steady_stage;
}
