#include "pipeline/echo/echo_filter.h"

#include <algorithm>
#include <bit>
#include <climits>
#include <cmath>
#include <cstring>
#include <stdexcept>

#include "pipeline/echo/echo_walk_avx2.h"

namespace echosight {

EchoFilter::EchoFilter(const FanGeometry& fan, const EchoFilterParams& params, bool allow_simd)
    : fan_(fan), params_(params) {
  if (const std::string e = fan.validate(); !e.empty()) throw std::invalid_argument("fan: " + e);
  if (const std::string e = params.validate(); !e.empty()) throw std::invalid_argument(e);
  const int nb = params_.beams, ns = params_.samples;
  stride_ = fan_.image_width;
  r0_ = fan_.radius_start_px;
  dr_ = (fan_.radius_stop_px - fan_.radius_start_px) / (ns - 1);
  if (static_cast<long long>(fan_.image_width) * fan_.image_height >= (1LL << 24) - 1)
    throw std::invalid_argument(
        "fan: frames above 16.7 Mpixel are not supported by the echo filter's taps");
  // Padded so the prefetch in process() may look kPrefetchAhead taps past the last beam.
  taps_.reset(new std::uint32_t[static_cast<std::size_t>(nb) * ns + kPrefetchAhead]);
  std::fill(taps_.get(), taps_.get() + static_cast<std::size_t>(nb) * ns + kPrefetchAhead,
            kOutside);
  gain_q12_.reset(new std::int32_t[ns]);
  angles_.reset(new float[nb]);
  hist_.reset(new std::uint32_t[256]);
  line_.reset(new std::int32_t[ns]);
  first_peak_.reset(new std::int32_t[nb]);
  has_tgc_ = params_.tgc_db_per_cm != 0.0;

  const double blank_px = params_.blank_near_mm / params_.mm_per_px;
  first_sample_ = std::clamp(static_cast<int>(std::ceil(blank_px / dr_)), 0, ns - 1);
  for (int s = 0; s < ns; ++s) {
    const double range_cm = (s * dr_) * params_.mm_per_px * 0.1;
    const double g = std::pow(10.0, params_.tgc_db_per_cm * range_cm / 20.0);
    gain_q12_[s] = static_cast<std::int32_t>(std::lround(std::min(g, 1e5) * 4096.0));
  }
  int inside = 0;
  for (int b = 0; b < nb; ++b) {
    double sx, sy, dx, dy;
    fan_.beam(b, nb, &sx, &sy, &dx, &dy);
    angles_[b] = static_cast<float>(fan_.beam_angle_rad(b, nb));
    for (int s = 0; s < ns; ++s) {
      const double r = r0_ + s * dr_;
      const double x = sx + r * dx, y = sy + r * dy;
      std::uint32_t& t = taps_[static_cast<std::size_t>(b) * ns + s];
      // All four pixels of the bilinear block must lie inside the fan: a block straddling the
      // fan's edge would blend in the scanner's overlays drawn right next to it.
      // (A neighbour with zero weight does not count.)
      const double fx0 = std::floor(x), fy0 = std::floor(y);
      const double nx = x > fx0 ? fx0 + 1 : fx0, ny = y > fy0 ? fy0 + 1 : fy0;
      if (!fan_.contains(x, y) || !fan_.contains(fx0, fy0) || !fan_.contains(nx, fy0) ||
          !fan_.contains(fx0, ny) || !fan_.contains(nx, ny) || fx0 + 1 > fan_.image_width - 1 ||
          fy0 + 1 > fan_.image_height - 1) {
        t = kOutside;
        continue;
      }
      const int ix = static_cast<int>(std::floor(x)), iy = static_cast<int>(std::floor(y));
      const auto fx = static_cast<std::uint32_t>(std::min(15.0, std::floor((x - ix) * 16.0)));
      const auto fy = static_cast<std::uint32_t>(std::min(15.0, std::floor((y - iy) * 16.0)));
      t = static_cast<std::uint32_t>(iy * stride_ + ix) | (fx << 24) | (fy << 28);
      ++inside;
    }
  }
  if (inside == 0)
    throw std::invalid_argument(
        "fan: no polar sample falls inside the fan and the frame (empty fan)");

  // The eight-beam walk (echo_walk_avx2.h) reads each row's pixels as the 4 bytes ending at
  // the block's right pixel, so it needs every pixel offset >= 2; it has no TGC (a gain
  // product needs 64 bits). Otherwise the scalar walk runs, with the same results.
  bool offsets_ok = true;
  for (std::size_t i = 0; i < static_cast<std::size_t>(nb) * ns; ++i)
    offsets_ok = offsets_ok && (taps_[i] == kOutside || (taps_[i] & 0xFFFFFFu) >= 2);
  use_avx2_ = allow_simd && !has_tgc_ && offsets_ok && echo_simd::avx2_available();
  if (use_avx2_) {
    padded_beams_ = (nb + echo_simd::kLanes - 1) / echo_simd::kLanes * echo_simd::kLanes;
    taps_by_sample_.reset(new std::uint32_t[static_cast<std::size_t>(padded_beams_) * ns]);
    std::fill(taps_by_sample_.get(),
              taps_by_sample_.get() + static_cast<std::size_t>(padded_beams_) * ns, kOutside);
    for (int b = 0; b < nb; ++b)
      for (int s = 0; s < ns; ++s)
        taps_by_sample_[static_cast<std::size_t>(s) * padded_beams_ + b] =
            taps_[static_cast<std::size_t>(b) * ns + s];
    line8_.reset(new std::int32_t[static_cast<std::size_t>(ns) * echo_simd::kLanes]);
    walk_.taps_by_sample = taps_by_sample_.get();
    walk_.padded_beams = padded_beams_;
    walk_.taps_by_beam = taps_.get();
    walk_.beams = nb;
    walk_.first_sample = first_sample_;
    walk_.samples = ns;
    walk_.window = params_.smooth_window;
    walk_.min_run = params_.min_run;
    walk_.stride = stride_;
    walk_.prefetch_ahead = kPrefetchAhead;
    walk_.line = line8_.get();
  }
}

EchoFilter::~EchoFilter() = default;

bool EchoFilter::beam_search_range_px(int b, float* r_start, float* r_end) const {
  if (b < 0 || b >= params_.beams) return false;
  const int ns = params_.samples;
  const std::uint32_t* row = taps_.get() + static_cast<std::size_t>(b) * ns;
  int first = -1, last = -1;
  for (int s = first_sample_; s < ns; ++s)
    if (row[s] != kOutside) {
      if (first < 0) first = s;
      last = s;
    }
  if (first < 0) return false;
  *r_start = static_cast<float>(range_px_of_sample(first));
  *r_end = static_cast<float>(range_px_of_sample(last));
  return true;
}

// A tap packs the top-left pixel of its bilinear block (24 bits) and 4-bit fractions: 4 bytes
// per polar sample keeps the table half the size of the frame. The sample is grey * 256 in an
// int32; box sums of up to 31 fit easily, so the loops carry no float dependency chain.
namespace {
inline std::int32_t value_q8(const std::uint8_t* image, std::uint32_t tap, int stride) noexcept {
  if (tap == EchoFilter::kOutside) return 0;
  const std::uint8_t* p = image + (tap & 0xFFFFFFu);
  const int fx = static_cast<int>((tap >> 24) & 15u), fy = static_cast<int>(tap >> 28);
  // Each row's two pixels in one 16-bit load, and a * (16 - f) + b * f as 16 a + (b - a) f:
  // the walk is bound by its loads and multiplies, and the result is the same integer.
  static_assert(std::endian::native == std::endian::little, "pixel x in the low byte");
  std::uint16_t upper16, lower16;
  std::memcpy(&upper16, p, 2);
  std::memcpy(&lower16, p + stride, 2);
  const std::uint32_t upper = upper16, lower = lower16;  // 32-bit shifts, no partial registers
  const int a = static_cast<int>(upper & 0xFFu), b = static_cast<int>(upper >> 8);
  const int c = static_cast<int>(lower & 0xFFu), d = static_cast<int>(lower >> 8);
  const int top = 16 * a + (b - a) * fx;
  const int bot = 16 * c + (d - c) * fx;
  return 16 * top + (bot - top) * fy;
}
}  // namespace

inline std::int32_t EchoFilter::value_q16(const std::uint8_t* image, const std::uint32_t* row,
                                          int s, int stride) const noexcept {
  std::int32_t v = value_q8(image, row[s], stride);
  if (has_tgc_) {
    const std::int64_t g = static_cast<std::int64_t>(v) * gain_q12_[s] >> 12;
    v = static_cast<std::int32_t>(g < kMaxQ8 ? g : kMaxQ8);
  }
  return v;
}

namespace {
// The echo rule along one beam, shared by the first-echo walk and the shadow cue's walk past
// it: a run of at least min_run samples whose box sums stay above the threshold is an echo,
// peaking at its largest box sum.
struct EchoRun {
  int min_run;
  int start = -1;  // the current run above the threshold began here (-1: none)
  static int peak_of(const std::int32_t* line, int from, int to) noexcept {
    int peak = from;
    for (int j = from; j < to; ++j)
      if (line[j] > line[peak]) peak = j;
    return peak;
  }
  // Sample s (line[s] written): the peak of the echo that ended just before it, or -1.
  int step(const std::int32_t* line, int s, bool above) noexcept {
    if (above) {
      if (start < 0) start = s;
      return -1;
    }
    const int begun = start;
    start = -1;
    return begun >= 0 && s - begun >= min_run ? peak_of(line, begun, s) : -1;
  }
  // At the end of the beam (ns samples): the peak of a run still open, or -1.
  int end(const std::int32_t* line, int ns) const noexcept {
    return start >= 0 && ns - start >= min_run ? peak_of(line, start, ns) : -1;
  }
};
}  // namespace

template <bool kTgc, int kW>
int EchoFilter::first_echo_peak(const std::uint8_t* image, const std::uint32_t* row,
                                std::int32_t thr_sum) const noexcept {
  const int ns = params_.samples, w = kW > 0 ? kW : params_.smooth_window;
  const int min_run = params_.min_run, stride = stride_;
  std::int32_t* line = line_.get();
  std::int32_t window[32] = {};  // kW > 0: window[0] is the newest sample; else a ring
  std::int32_t sum = 0;
  int k = 0;
  EchoRun runs{min_run};
  for (int s = first_sample_; s < ns; ++s) {
    // The frame arrives cold from the grabber's core and a beam walks down it a row per
    // sample: fetch the rows a few samples ahead so the loads below hit the cache. (A
    // prefetch of an outside tap's bogus address is harmless: prefetches do not fault.)
    const std::uint32_t ahead = row[s + kPrefetchAhead] & 0xFFFFFFu;
    __builtin_prefetch(image + ahead);
    __builtin_prefetch(image + ahead + stride);
    std::int32_t v = value_q8(image, row[s], stride);
    if constexpr (kTgc) {
      const std::int64_t g = static_cast<std::int64_t>(v) * gain_q12_[s] >> 12;
      v = static_cast<std::int32_t>(g < kMaxQ8 ? g : kMaxQ8);
    }
    if constexpr (kW > 0) {
      sum += v - window[kW - 1];
      for (int j = kW - 1; j > 0; --j) window[j] = window[j - 1];
      window[0] = v;
    } else {
      sum += v - window[k];
      window[k] = v;
      if (++k == w) k = 0;
    }
    line[s] = sum;
    if (const int peak = runs.step(line, s, sum > thr_sum); peak >= 0) return peak;
  }
  return runs.end(line, ns);  // a run reaching the end of the beam, or none
}

int EchoFilter::next_echo_peak(const std::uint8_t* image, const std::uint32_t* row, int after,
                               std::int32_t thr_sum) const noexcept {
  const int ns = params_.samples, w = params_.smooth_window, min_run = params_.min_run;
  std::int32_t* line = line_.get();
  // The box at `after` again, from its w - 1 predecessors (a plain ring: off the hot path).
  std::int32_t window[32] = {};
  std::int32_t sum = 0;
  int k = 0;
  const int from = std::max(first_sample_, after - w + 1);
  for (int s = from; s <= after; ++s) {
    const std::int32_t v = value_q16(image, row, s, stride_);
    sum += v - window[k];
    window[k] = v;
    if (++k == w) k = 0;
    line[s] = sum;
  }
  bool in_first = true;  // still inside the run of the echo looked past
  EchoRun runs{min_run};
  for (int s = after + 1; s < ns; ++s) {
    const std::int32_t v = value_q16(image, row, s, stride_);
    sum += v - window[k];
    window[k] = v;
    if (++k == w) k = 0;
    line[s] = sum;
    if (in_first) {
      in_first = sum > thr_sum;
      continue;
    }
    if (const int peak = runs.step(line, s, sum > thr_sum); peak >= 0) return peak;
  }
  return runs.end(line, ns);
}

std::uint32_t EchoFilter::process(const std::uint8_t* image, Echo* out,
                                  EchoFrameStats* stats) noexcept {
  const int nb = params_.beams, ns = params_.samples;
  const int w = params_.smooth_window;
  const float to_grey = 1.0f / (256.0f * static_cast<float>(w));  // box sum -> mean grey
  const int stride = stride_;  // a local: stores to the int32 buffers could alias a member

  // Noise: median and MAD of the smoothed signal (what the threshold is compared with) on a
  // sparse subset of beams, from a 256-bin histogram (no sorting, no heap).
  std::fill(hist_.get(), hist_.get() + 256, 0u);
  std::uint32_t n = 0;
  for (int b = 0; b < nb; b += params_.noise_stride_beams) {
    const std::uint32_t* row = &taps_[static_cast<std::size_t>(b) * ns];
    std::int32_t window[32] = {};
    std::int32_t sum = 0;
    int k = 0, stride_left = w - 1;  // counters, not %: an integer division per sample shows
    for (int s = first_sample_; s < ns; ++s) {
      // This pass touches the cold frame first (see first_echo_peak).
      const std::uint32_t ahead = row[s + kPrefetchAhead] & 0xFFFFFFu;
      __builtin_prefetch(image + ahead);
      __builtin_prefetch(image + ahead + stride);
      const std::int32_t v = value_q16(image, row, s, stride);
      sum += v - window[k];
      window[k] = v;
      if (++k == w) k = 0;
      if (stride_left-- > 0) continue;
      stride_left = params_.noise_stride_samples - 1;
      if (row[s] == kOutside) continue;
      ++hist_[std::min(255, static_cast<int>(static_cast<float>(sum) * to_grey))];
      ++n;
    }
  }
  float median = 0, sigma = 0;
  if (n > 0) {
    std::uint32_t acc = 0;
    int m = 0;
    for (; m < 256; ++m) {
      acc += hist_[m];
      if (2 * acc >= n) break;
    }
    median = static_cast<float>(m);
    // MAD: grow a window around the median until it holds half the samples.
    acc = hist_[m];
    int d = 0;
    while (2 * acc < n && d < 256) {
      ++d;
      if (m - d >= 0) acc += hist_[m - d];
      if (m + d < 256) acc += hist_[m + d];
    }
    sigma = 1.4826f * static_cast<float>(d);
  }
  const float thr = std::max(static_cast<float>(params_.threshold_abs),
                             median + static_cast<float>(params_.noise_k) * sigma);
  // The threshold in box-sum units; a smoothed value above it is above thr grey.
  const std::int64_t thr_sum64 = static_cast<std::int64_t>(thr * 256.0f * static_cast<float>(w));
  const std::int32_t thr_sum =
      static_cast<std::int32_t>(std::min<std::int64_t>(thr_sum64, INT32_MAX));

  // A causal box of width w reports the mean of s-w+1..s: its peak lags the signal's by this.
  const float lag = 0.5f * static_cast<float>(w - 1);
  std::uint32_t count = 0;
  const std::int32_t* line = line_.get();
  // The beam walk specialised for the shipped window (3) and no extra TGC: the window then
  // lives in registers and the TGC test leaves the per-sample loop.
  const auto first_echo = [&](const std::uint32_t* row) noexcept {
    if (has_tgc_) return first_echo_peak<true, 0>(image, row, thr_sum);
    if (w == 3) return first_echo_peak<false, 3>(image, row, thr_sum);
    return first_echo_peak<false, 0>(image, row, thr_sum);
  };
  // The echo of beam b peaking at sample `peak`, whose box sums line(j) are at hand.
  const auto emit_to = [&](Echo& o, int b, int peak, const auto& line) noexcept {
    float offset = 0;
    if (peak > first_sample_ && peak + 1 < ns) {
      const float a = static_cast<float>(line(peak - 1)), c = static_cast<float>(line(peak)),
                  e = static_cast<float>(line(peak + 1));
      const float den = a - 2 * c + e;
      if (den < 0) offset = std::clamp(0.5f * (a - e) / den, -0.5f, 0.5f);
    }
    o.beam = static_cast<std::uint16_t>(b);
    o.range_px = static_cast<float>(range_px_of_sample(peak + offset - lag));
    o.angle_rad = angles_[b];
    o.intensity = static_cast<float>(line(peak)) * to_grey;
  };
  std::int32_t* first_peak = first_peak_.get();
  const auto emit = [&](int b, int peak, const auto& line) noexcept {
    first_peak[count] = peak;
    emit_to(out[count++], b, peak, line);
  };
  if (use_avx2_) {
    walk_.image = image;  // the rest of walk_ is fixed at construction
    walk_.thr_sum = thr_sum;
    const std::int32_t* line8 = line8_.get();
    for (int g = 0; g < padded_beams_ / echo_simd::kLanes; ++g) {
      int peaks[echo_simd::kLanes];
      echo_simd::first_echo_peaks_avx2(walk_, g, peaks);
      for (int l = 0; l < echo_simd::kLanes; ++l) {
        const int b = g * echo_simd::kLanes + l;
        if (b >= nb || peaks[l] < 0) continue;
        emit(b, peaks[l], [&](int j) { return line8[j * echo_simd::kLanes + l]; });
      }
    }
  } else {
    for (int b = 0; b < nb; ++b) {
      const int peak = first_echo(&taps_[static_cast<std::size_t>(b) * ns]);
      if (peak >= 0) emit(b, peak, [&](int j) { return line[j]; });
    }
  }
  std::uint32_t looked_past = 0;
  if (params_.look_past_grey > 0) {
    const float margin = static_cast<float>(params_.look_past_grey);
    const std::int32_t* ln = line_.get();
    for (std::uint32_t i = 0; i < count; ++i) {
      Echo& e = out[i];
      const std::uint32_t* row = &taps_[static_cast<std::size_t>(e.beam) * ns];
      int peak = first_peak[i];
      for (int step = 0; step < params_.look_past_max; ++step) {
        const int next = next_echo_peak(image, row, peak, thr_sum);
        if (next < 0 || static_cast<float>(ln[next]) * to_grey < e.intensity + margin) break;
        emit_to(e, e.beam, next, [&](int j) { return ln[j]; });
        peak = next;
        ++looked_past;
      }
    }
  }
  if (stats) {
    stats->median = median;
    stats->sigma = sigma;
    stats->threshold = thr;
    stats->echoes = count;
    stats->looked_past = looked_past;
  }
  return count;
}

}  // namespace echosight
