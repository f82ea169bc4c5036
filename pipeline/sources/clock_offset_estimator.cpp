#include "pipeline/sources/clock_offset_estimator.h"

#include <algorithm>
#include <cmath>

namespace echosight {

void ClockOffsetEstimator::reset() noexcept {
  block_count_ = block_head_ = current_n_ = 0;
  drift_ = 0;
  have_drift_ = have_drift_ref_ = false;
  samples_ = 0;
}

double ClockOffsetEstimator::offset_ns(TimeNs d) const noexcept {
  // Lower envelope: every block minimum carried to d along the drift, and the open block.
  double best = current_n_ > 0
                    ? current_.offset_ns + drift_ * static_cast<double>(d - current_.device_ns)
                    : INFINITY;
  for (int i = 0; i < block_count_; ++i) {
    const Block& b = blocks_[(block_head_ + i) % kBlocks];
    best = std::min(best, b.offset_ns + drift_ * static_cast<double>(d - b.device_ns));
  }
  return best;
}

void ClockOffsetEstimator::close_block() noexcept {
  // Drift from this block's minimum against a reference minimum far enough back that the
  // transport jitter (tens of microseconds) is small against the baseline.
  if (!have_drift_ref_) {
    drift_ref_ = current_;
    have_drift_ref_ = true;
  } else {
    const double base = static_cast<double>(current_.device_ns - drift_ref_.device_ns);
    if (base >= p_.min_baseline_s * 1e9) {
      const double measured = (current_.offset_ns - drift_ref_.offset_ns) / base;
      const double lim = p_.max_drift_ppm * 1e-6;
      // The first measurement is taken whole (the envelope is biased until drift is known);
      // later ones are blended so one bad block cannot bend the mapping.
      drift_ = std::clamp(have_drift_ ? drift_ + p_.drift_gain * (measured - drift_) : measured,
                          -lim, lim);
      have_drift_ = true;
      drift_ref_ = current_;
    }
  }
  if (block_count_ == kBlocks) {
    block_head_ = (block_head_ + 1) % kBlocks;
    --block_count_;
  }
  blocks_[(block_head_ + block_count_) % kBlocks] = current_;
  ++block_count_;
  current_n_ = 0;
}

void ClockOffsetEstimator::feed(TimeNs device_ns, TimeNs host_ns) noexcept {
  const double o = static_cast<double>(host_ns - device_ns);
  if (samples_ > 0) {
    const bool backwards = device_ns < last_device_;
    const bool jumped = o < offset_ns(device_ns) - p_.reset_jump_s * 1e9;
    if (backwards || jumped) {
      reset();
      ++resets_;
    }
  }
  last_device_ = device_ns;
  ++samples_;
  // Compare on the drift-corrected scale so an older minimum does not win by drift alone.
  if (current_n_ == 0 ||
      o < current_.offset_ns + drift_ * static_cast<double>(device_ns - current_.device_ns)) {
    current_.device_ns = device_ns;
    current_.offset_ns = o;
  }
  if (++current_n_ >= p_.block_samples) close_block();
}

bool ClockOffsetEstimator::to_host(TimeNs device_ns, TimeNs* host_ns) const noexcept {
  if (samples_ == 0) return false;
  *host_ns = device_ns + static_cast<TimeNs>(std::llround(offset_ns(device_ns)));
  return true;
}

}  // namespace echosight
