#include "pipeline/echo/echo_walk_avx2.h"

#include <immintrin.h>

#include <algorithm>

namespace echosight::echo_simd {

bool avx2_available() noexcept { return __builtin_cpu_supports("avx2"); }

__attribute__((target("avx2"))) void first_echo_peaks_avx2(const BeamGroupWalk& w, int group,
                                                           int peak[kLanes]) noexcept {
  const __m256i zero = _mm256_setzero_si256();
  const __m256i all = _mm256_set1_epi32(-1);  // also kOutside and "no run"
  const __m256i low24 = _mm256_set1_epi32(0xFFFFFF), fifteen = _mm256_set1_epi32(15);
  const __m256i byte = _mm256_set1_epi32(0xFF), two = _mm256_set1_epi32(2);
  const __m256i stride = _mm256_set1_epi32(w.stride), thr = _mm256_set1_epi32(w.thr_sum);
  const __m256i run_less_one = _mm256_set1_epi32(w.min_run - 1);
  const int* base = reinterpret_cast<const int*>(w.image);
  // The first and last real beam of the group: the rows a few samples ahead of both are
  // fetched, and the beams between them lie between them on the frame.
  const int b0 = kLanes * group, b1 = std::min(b0 + kLanes, w.beams) - 1;
  const std::uint32_t* row0 = w.taps_by_beam + static_cast<std::size_t>(b0) * w.samples;
  const std::uint32_t* row1 = w.taps_by_beam + static_cast<std::size_t>(b1) * w.samples;
  const std::uint32_t* col = w.taps_by_sample + b0;

  __m256i window[32];
  for (int i = 0; i < w.window; ++i) window[i] = zero;
  __m256i sum = zero, run_start = all, end = all, done = zero;
  int k = 0;
  for (int s = w.first_sample; s < w.samples; ++s) {
    for (const std::uint32_t* row : {row0, row1}) {
      const std::uint32_t ahead = row[s + w.prefetch_ahead] & 0xFFFFFFu;
      __builtin_prefetch(w.image + ahead);
      __builtin_prefetch(w.image + ahead + w.stride);
    }
    const __m256i t = _mm256_loadu_si256(
        reinterpret_cast<const __m256i*>(col + static_cast<std::size_t>(s) * w.padded_beams));
    const __m256i inside = _mm256_xor_si256(_mm256_cmpeq_epi32(t, all), all);
    // The 4 bytes ending at the block's right pixel: the two pixels are the upper bytes.
    const __m256i at = _mm256_sub_epi32(_mm256_and_si256(t, low24), two);
    const __m256i up = _mm256_mask_i32gather_epi32(zero, base, at, inside, 1);
    const __m256i lo =
        _mm256_mask_i32gather_epi32(zero, base, _mm256_add_epi32(at, stride), inside, 1);
    const __m256i fx = _mm256_and_si256(_mm256_srli_epi32(t, 24), fifteen);
    const __m256i fy = _mm256_srli_epi32(t, 28);
    const __m256i a = _mm256_and_si256(_mm256_srli_epi32(up, 16), byte);
    const __m256i b = _mm256_srli_epi32(up, 24);
    const __m256i c = _mm256_and_si256(_mm256_srli_epi32(lo, 16), byte);
    const __m256i d = _mm256_srli_epi32(lo, 24);
    const __m256i top =
        _mm256_add_epi32(_mm256_slli_epi32(a, 4), _mm256_mullo_epi32(_mm256_sub_epi32(b, a), fx));
    const __m256i bot =
        _mm256_add_epi32(_mm256_slli_epi32(c, 4), _mm256_mullo_epi32(_mm256_sub_epi32(d, c), fx));
    const __m256i v = _mm256_add_epi32(_mm256_slli_epi32(top, 4),
                                       _mm256_mullo_epi32(_mm256_sub_epi32(bot, top), fy));
    sum = _mm256_add_epi32(sum, _mm256_sub_epi32(v, window[k]));
    window[k] = v;
    if (++k == w.window) k = 0;
    _mm256_storeu_si256(reinterpret_cast<__m256i*>(w.line + static_cast<std::size_t>(s) * kLanes),
                        sum);

    const __m256i here = _mm256_set1_epi32(s);
    const __m256i above = _mm256_cmpgt_epi32(sum, thr);
    const __m256i in_run = _mm256_cmpgt_epi32(run_start, all);  // run_start >= 0
    const __m256i starts = _mm256_andnot_si256(done, _mm256_andnot_si256(in_run, above));
    const __m256i ended = _mm256_andnot_si256(done, _mm256_andnot_si256(above, in_run));
    const __m256i long_enough = _mm256_and_si256(
        ended, _mm256_cmpgt_epi32(_mm256_sub_epi32(here, run_start), run_less_one));
    run_start = _mm256_blendv_epi8(run_start, here, starts);
    run_start = _mm256_blendv_epi8(run_start, all, _mm256_andnot_si256(long_enough, ended));
    end = _mm256_blendv_epi8(end, here, long_enough);
    done = _mm256_or_si256(done, long_enough);
    if (_mm256_movemask_ps(_mm256_castsi256_ps(done)) == 0xFF) break;  // every lane has its echo
  }

  alignas(32) int starts_at[kLanes], ends_at[kLanes], finished[kLanes];
  _mm256_store_si256(reinterpret_cast<__m256i*>(starts_at), run_start);
  _mm256_store_si256(reinterpret_cast<__m256i*>(ends_at), end);
  _mm256_store_si256(reinterpret_cast<__m256i*>(finished), done);
  for (int l = 0; l < kLanes; ++l) {
    int stop = ends_at[l];
    if (!finished[l]) {  // a run still open at the end of the beam counts if long enough
      if (starts_at[l] < 0 || w.samples - starts_at[l] < w.min_run) {
        peak[l] = -1;
        continue;
      }
      stop = w.samples;
    }
    int p = starts_at[l];
    for (int j = p + 1; j < stop; ++j)
      if (w.line[static_cast<std::size_t>(j) * kLanes + l] >
          w.line[static_cast<std::size_t>(p) * kLanes + l])
        p = j;
    peak[l] = p;
  }
}

}  // namespace echosight::echo_simd
