#include "inference/fps.h"

#include <algorithm>
#include <limits>

namespace echosight::seg {

namespace {
// The one distance both samplers use, so their floats are identical.
inline float dist2(float ax, float ay, float az, float bx, float by, float bz) noexcept {
  const float dx = ax - bx, dy = ay - by, dz = az - bz;
  return dx * dx + dy * dy + dz * dz;
}
constexpr float kInf = std::numeric_limits<float>::infinity();
}  // namespace

void farthest_point_sample_plain(const float* xyz, std::size_t n, std::size_t k, std::size_t start,
                                 std::uint32_t* out, std::uint32_t* nearest) {
  std::vector<float> d(n, kInf);
  std::size_t cur = start;
  for (std::size_t j = 0; j < k; ++j) {
    out[j] = static_cast<std::uint32_t>(cur);
    const float* c = xyz + 3 * cur;
    float best = -1;
    std::size_t arg = 0;
    for (std::size_t i = 0; i < n; ++i) {
      const float e = dist2(xyz[3 * i], xyz[3 * i + 1], xyz[3 * i + 2], c[0], c[1], c[2]);
      if (e < d[i]) {
        d[i] = e;
        if (nearest) nearest[i] = static_cast<std::uint32_t>(j);
      }
      if (d[i] > best) {
        best = d[i];
        arg = i;
      }
    }
    cur = arg;
  }
}

FarthestPointSampler::FarthestPointSampler(std::size_t max_points)
    : capacity_(max_points),
      order_(max_points),
      x_(max_points),
      y_(max_points),
      z_(max_points),
      dist_(max_points),
      nearest_(max_points),
      buckets_(),
      stack_() {
  buckets_.reserve(2 * (max_points / (kBucketSize / 2) + 1));
  stack_.reserve(256);
}

void FarthestPointSampler::build(std::uint32_t begin, std::uint32_t end) noexcept {
  stack_.clear();
  stack_.push_back(begin);
  stack_.push_back(end);
  while (!stack_.empty()) {
    const std::uint32_t e = stack_.back();
    stack_.pop_back();
    const std::uint32_t b = stack_.back();
    stack_.pop_back();
    float lo[3] = {kInf, kInf, kInf}, hi[3] = {-kInf, -kInf, -kInf};
    for (std::uint32_t s = b; s < e; ++s)
      for (int a = 0; a < 3; ++a) {
        const float v = xyz_[3 * order_[s] + static_cast<std::uint32_t>(a)];
        lo[a] = std::min(lo[a], v);
        hi[a] = std::max(hi[a], v);
      }
    if (e - b <= kBucketSize) {
      Bucket bk{b, e, {lo[0], lo[1], lo[2]}, {hi[0], hi[1], hi[2]}, kInf, order_[b]};
      buckets_.push_back(bk);
      continue;
    }
    int axis = 0;
    for (int a = 1; a < 3; ++a)
      if (hi[a] - lo[a] > hi[axis] - lo[axis]) axis = a;
    const std::uint32_t mid = b + (e - b) / 2;
    const float* xyz = xyz_;
    std::nth_element(order_.begin() + b, order_.begin() + mid, order_.begin() + e,
                     [xyz, axis](std::uint32_t p, std::uint32_t q) {
                       return xyz[3 * p + static_cast<std::uint32_t>(axis)] <
                              xyz[3 * q + static_cast<std::uint32_t>(axis)];
                     });
    // Depth-first keeps the stack small (<= 2 log2(n / kBucketSize) entries).
    stack_.push_back(mid);
    stack_.push_back(e);
    stack_.push_back(b);
    stack_.push_back(mid);
  }
}

void FarthestPointSampler::update_bucket(Bucket& bk, float px, float py, float pz,
                                         std::uint32_t pick) noexcept {
  const std::uint32_t b = bk.begin, e = bk.end;
  float* __restrict d = dist_.data();
  const float* __restrict x = x_.data();
  const float* __restrict y = y_.data();
  const float* __restrict z = z_.data();
  std::uint32_t* __restrict near = nearest_.data();
  for (std::uint32_t s = b; s < e; ++s) {
    const float v = dist2(x[s], y[s], z[s], px, py, pz);
    const bool closer = v < d[s];
    d[s] = closer ? v : d[s];
    near[s] = closer ? pick : near[s];
  }
  float best = -1;
  std::uint32_t arg = 0;
  for (std::uint32_t s = b; s < e; ++s)
    if (d[s] > best || (d[s] == best && order_[s] < arg)) {
      best = d[s];
      arg = order_[s];
    }
  bk.max_dist = best;
  bk.arg = arg;
}

bool FarthestPointSampler::sample(const float* xyz, std::size_t n, std::size_t k, std::size_t start,
                                  std::uint32_t* out, std::uint32_t* nearest) noexcept {
  if (n == 0 || n > capacity_ || start >= n) return false;
  xyz_ = xyz;
  for (std::uint32_t i = 0; i < n; ++i) order_[i] = i;
  buckets_.clear();
  build(0, static_cast<std::uint32_t>(n));
  for (std::size_t s = 0; s < n; ++s) {
    x_[s] = xyz[3 * order_[s]];
    y_[s] = xyz[3 * order_[s] + 1];
    z_[s] = xyz[3 * order_[s] + 2];
    dist_[s] = kInf;
  }
  std::size_t cur = start;
  for (std::size_t j = 0; j < k; ++j) {
    out[j] = static_cast<std::uint32_t>(cur);
    const float px = xyz[3 * cur], py = xyz[3 * cur + 1], pz = xyz[3 * cur + 2];
    float best = -1;
    std::uint32_t arg = 0;
    for (Bucket& bk : buckets_) {
      const float dx = std::max({0.0f, bk.lo[0] - px, px - bk.hi[0]});
      const float dy = std::max({0.0f, bk.lo[1] - py, py - bk.hi[1]});
      const float dz = std::max({0.0f, bk.lo[2] - pz, pz - bk.hi[2]});
      const float bound = dx * dx + dy * dy + dz * dz;
      // Skip only when every point's distance to the pick is surely >= its current distance.
      if (!(bound * (1.0f - 1e-5f) > bk.max_dist))
        update_bucket(bk, px, py, pz, static_cast<std::uint32_t>(j));
      if (bk.max_dist > best || (bk.max_dist == best && bk.arg < arg)) {
        best = bk.max_dist;
        arg = bk.arg;
      }
    }
    cur = arg;
  }
  if (nearest)
    for (std::size_t s = 0; s < n; ++s) nearest[order_[s]] = nearest_[s];
  return true;
}

}  // namespace echosight::seg
