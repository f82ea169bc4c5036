#pragma once
// Keeps the memory libtorch frees for its next allocation instead of giving it back to the
// kernel: glibc's defaults unmap a freed block of more than 128 KiB (the threshold then follows
// the sizes freed, up to 32 MiB) and trim the heap's free top above 128 KiB, so each batch's
// activations were mapped, faulted in page by page and unmapped again. Measured (2026-12-25,
// 2-core dev VM, `--preset cpu --skip 2 --train-points 256 --threads 2`): a third of the
// trainer's CPU time was the kernel's (page faults, 150 000 a second); with these settings an
// epoch of the 1800 partial centroid clouds took 10.5 s instead of 14.7 s and one of the 600 scan
// clouds 3.6 s instead of 10.0 s, with the same losses to the last digit. Training-time
// programs only (the daemon's hot path allocates nothing after start-up).
namespace echosight::training {

// mallopt: a fixed 32 MiB mmap threshold (the largest glibc allows), no trimming below 1 GiB of
// free heap top, 256 MiB of padding per heap growth. Call first thing in main().
void keep_freed_memory_for_reuse() noexcept;

}  // namespace echosight::training
