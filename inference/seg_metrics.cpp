#include "inference/seg_metrics.h"

namespace echosight::seg {

std::uint64_t ConfusionMatrix::total() const noexcept {
  std::uint64_t s = 0;
  for (auto v : m_) s += v;
  return s;
}

std::uint64_t ConfusionMatrix::truth_count(int c) const noexcept {
  std::uint64_t s = 0;
  for (int p = 0; p < n_; ++p) s += at(c, p);
  return s;
}

double ConfusionMatrix::class_accuracy(int c) const noexcept {
  const std::uint64_t t = truth_count(c);
  return t ? static_cast<double>(at(c, c)) / static_cast<double>(t) : -1.0;
}

double ConfusionMatrix::iou(int c) const noexcept {
  std::uint64_t uni = truth_count(c);
  for (int t = 0; t < n_; ++t)
    if (t != c) uni += at(t, c);
  return uni ? static_cast<double>(at(c, c)) / static_cast<double>(uni) : -1.0;
}

double ConfusionMatrix::class_mean() const noexcept {
  double s = 0;
  int k = 0;
  for (int c = 0; c < n_; ++c)
    if (const double a = class_accuracy(c); a >= 0) s += a, ++k;
  return k ? s / k : 0.0;
}

double ConfusionMatrix::overall() const noexcept {
  std::uint64_t d = 0;
  for (int c = 0; c < n_; ++c) d += at(c, c);
  const std::uint64_t t = total();
  return t ? static_cast<double>(d) / static_cast<double>(t) : 0.0;
}

double ConfusionMatrix::mean_iou() const noexcept {
  double s = 0;
  int k = 0;
  for (int c = 0; c < n_; ++c)
    if (const double a = iou(c); a >= 0) s += a, ++k;
  return k ? s / k : 0.0;
}

}  // namespace echosight::seg
