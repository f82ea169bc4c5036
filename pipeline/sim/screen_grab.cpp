#include "pipeline/sim/screen_grab.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <stdexcept>

#include "pipeline/sim/sim_random.h"

namespace echosight {

namespace {
constexpr std::uint64_t kGrabNoise = 0x76676120;  // "vga "

// Spans of an area resampling from n * s display pixels to n: output i covers the display
// edge interval [s i, s (i + 1)); each display pixel u (edges [u, u + 1)) weighs its overlap / s.
void area_spans(int n, int display_n, double s, int max_taps, std::vector<int>* first,
                std::vector<int>* count, std::vector<float>* w) {
  first->assign(static_cast<std::size_t>(n), 0);
  count->assign(static_cast<std::size_t>(n), 0);
  w->assign(static_cast<std::size_t>(n) * max_taps, 0.0f);
  for (int i = 0; i < n; ++i) {
    const double a = s * i, b = s * (i + 1);
    const int u0 = static_cast<int>(std::floor(a + 1e-9));
    const int u1 = std::min(display_n, static_cast<int>(std::ceil(b - 1e-9)));
    (*first)[i] = u0;
    int c = 0;
    for (int u = u0; u < u1 && c < max_taps; ++u, ++c)
      (*w)[static_cast<std::size_t>(i) * max_taps + c] =
          static_cast<float>((std::min<double>(b, u + 1) - std::max<double>(a, u)) / s);
    (*count)[i] = c;
  }
}

}  // namespace

ScreenGrab::ScreenGrab(std::shared_ptr<const Simulation> sim)
    : sim_(std::move(sim)),
      renderer_(sim_, sim_->config().grab.scanner_scale),
      scale_(sim_->config().grab.scanner_scale) {
  const SimConfig& c = sim_->config();
  w_ = c.fan.image_width;
  h_ = c.fan.image_height;
  dw_ = renderer_.width();
  dh_ = renderer_.height();
  noise_sigma_ = c.noise ? c.grab.analog_noise : 0.0;
  if (scale_ > 1.0) {
    area_spans(w_, dw_, scale_, kMaxTaps, &col_first_, &col_count_, &col_w_);
    area_spans(h_, dh_, scale_, kMaxTaps, &row_first_, &row_count_, &row_w_);
    display_.reset(new std::uint8_t[static_cast<std::size_t>(dw_) * dh_]);
    rows_.reset(new float[static_cast<std::size_t>(dh_) * w_]);
  }
  previous_.reset(new std::uint8_t[static_cast<std::size_t>(w_) * h_]);
  for (int i = 0; i < 4096; ++i)
    gauss_lut_[i] = static_cast<float>(sim_random::normal_quantile((i + 0.5) / 4096.0));
}

void ScreenGrab::resample(const std::uint8_t* display, std::uint8_t* dst) noexcept {
  for (int y = 0; y < dh_; ++y) {
    const std::uint8_t* src = display + static_cast<std::size_t>(y) * dw_;
    float* out = rows_.get() + static_cast<std::size_t>(y) * w_;
    for (int x = 0; x < w_; ++x) {
      const float* wt = col_w_.data() + static_cast<std::size_t>(x) * kMaxTaps;
      const std::uint8_t* p = src + col_first_[x];
      float v = 0;
      for (int i = 0; i < col_count_[x]; ++i) v += wt[i] * p[i];
      out[x] = v;
    }
  }
  for (int y = 0; y < h_; ++y) {
    const float* wt = row_w_.data() + static_cast<std::size_t>(y) * kMaxTaps;
    std::uint8_t* out = dst + static_cast<std::size_t>(y) * w_;
    for (int x = 0; x < w_; ++x) {
      float v = 0;
      for (int i = 0; i < row_count_[y]; ++i)
        v += wt[i] * rows_[static_cast<std::size_t>(row_first_[y] + i) * w_ + x];
      out[x] = static_cast<std::uint8_t>(std::clamp(v + 0.5f, 0.0f, 255.0f));
    }
  }
}

void ScreenGrab::compose(std::uint64_t k, std::uint8_t* dst) noexcept {
  const double t = seconds_from_ns(sim_->frame_time_ns(k));
  if (scale_ > 1.0) {
    renderer_.render(t, k, display_.get());
    resample(display_.get(), dst);
  } else {
    renderer_.render(t, k, dst);
  }
}

void ScreenGrab::grab(std::uint64_t k, std::uint8_t* dst) noexcept {
  const int tear = sim_->frame_tear_row(k);
  compose(sim_->frame_duplicated(k) ? k - 1 : k, dst);
  if (tear > 0) {
    compose(k - 1, previous_.get());
    const std::size_t off = static_cast<std::size_t>(tear) * w_;
    std::memcpy(dst + off, previous_.get() + off, static_cast<std::size_t>(h_ - tear) * w_);
  }
  if (noise_sigma_ > 0) {
    const std::uint64_t key = sim_random::hash(sim_->config().seed, kGrabNoise, k);
    const float sigma = static_cast<float>(noise_sigma_);
    const std::size_t n = static_cast<std::size_t>(w_) * h_;
    for (std::size_t i = 0; i < n; ++i) {
      const float v = dst[i] + sigma * gauss_lut_[sim_random::mix64(key + i) & 4095];
      dst[i] = static_cast<std::uint8_t>(std::clamp(v + 0.5f, 0.0f, 255.0f));
    }
  }
}

}  // namespace echosight
