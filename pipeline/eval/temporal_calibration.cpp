#include "pipeline/eval/temporal_calibration.h"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

namespace echosight {

namespace {

double median(std::vector<double> v) {
  if (v.empty()) return 0;
  const std::size_t k = v.size() / 2;
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(k), v.end());
  return v[k];
}

// Least-squares line through (x, y) in the form n . p = c, n unit (total least squares: no
// preferred axis, so steep lines work too).
bool fit_line(const std::vector<Eigen::Vector2d>& pts, Eigen::Vector2d* n, double* c) {
  if (pts.size() < 2) return false;
  Eigen::Vector2d m = Eigen::Vector2d::Zero();
  for (const auto& p : pts) m += p;
  m /= static_cast<double>(pts.size());
  Eigen::Matrix2d cov = Eigen::Matrix2d::Zero();
  for (const auto& p : pts) cov += (p - m) * (p - m).transpose();
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> es(cov);
  *n = es.eigenvectors().col(0);  // smallest eigenvalue: the normal
  *c = n->dot(m);
  return true;
}

}  // namespace

bool detect_bottom_line(const std::uint8_t* image, int width, int height, const FanGeometry& fan,
                        const LineDetectOptions& o, double* distance_px) {
  const int total = 1024;  // beams of the fan; the middle beam_span of them are sampled
  const int first = static_cast<int>(std::lround(0.5 * (1.0 - o.beam_span) * (total - 1)));
  const int last = total - 1 - first;
  std::vector<Eigen::Vector2d> pts;
  std::vector<double> prof;
  for (int s = 0; s < o.scanlines; ++s) {
    const int b = o.scanlines > 1 ? first + (last - first) * s / (o.scanlines - 1) : total / 2;
    double sx, sy, dx, dy;
    fan.beam(b, total, &sx, &sy, &dx, &dy);
    const double r0 = fan.radius_start_px + o.skip_near_px, r1 = fan.radius_stop_px;
    prof.clear();
    for (double r = r0; r <= r1; r += 1.0) {
      const int x = static_cast<int>(std::lround(sx + r * dx)),
                y = static_cast<int>(std::lround(sy + r * dy));
      if (x < 0 || y < 0 || x >= width || y >= height || !fan.contains(x, y)) {
        prof.push_back(-1);
        continue;
      }
      prof.push_back(image[static_cast<std::size_t>(y) * width + x]);
    }
    if (prof.empty()) continue;
    // Box-smooth over 5 samples so a single speckle grain is not the peak.
    std::vector<double> sm(prof.size(), 0);
    for (std::size_t i = 0; i < prof.size(); ++i) {
      double acc = 0;
      int n = 0;
      for (int k = -2; k <= 2; ++k) {
        const std::ptrdiff_t j = static_cast<std::ptrdiff_t>(i) + k;
        if (j < 0 || j >= static_cast<std::ptrdiff_t>(prof.size()) || prof[j] < 0) continue;
        acc += prof[j];
        ++n;
      }
      sm[i] = n ? acc / n : -1;
    }
    const std::size_t pk =
        static_cast<std::size_t>(std::max_element(sm.begin(), sm.end()) - sm.begin());
    if (sm[pk] < o.min_peak) continue;
    const double thr = o.peak_fraction * sm[pk];
    std::size_t a = pk, e = pk;
    while (a > 0 && sm[a - 1] >= thr) --a;
    while (e + 1 < sm.size() && sm[e + 1] >= thr) ++e;
    double w = 0, wr = 0;
    for (std::size_t i = a; i <= e; ++i) {
      w += sm[i];
      wr += sm[i] * static_cast<double>(i);
    }
    const double r = r0 + wr / w;
    pts.emplace_back(sx + r * dx, sy + r * dy);
  }
  if (static_cast<int>(pts.size()) < o.min_valid_scanlines) return false;
  Eigen::Vector2d n;
  double c;
  fit_line(pts, &n, &c);
  // Drop points further than 3 robust sigmas (1.4826 MAD, at least 1 px), refit.
  std::vector<double> res;
  for (const auto& p : pts) res.push_back(std::fabs(n.dot(p) - c));
  const double sigma = std::max(1.0, 1.4826 * median(res));
  std::vector<Eigen::Vector2d> keep;
  for (std::size_t i = 0; i < pts.size(); ++i)
    if (res[i] <= 3 * sigma) keep.push_back(pts[i]);
  if (static_cast<int>(keep.size()) < o.min_valid_scanlines) return false;
  fit_line(keep, &n, &c);
  Eigen::Vector2d origin(fan.origin_x_px, fan.origin_y_px);
  if (fan.kind == FanGeometry::Kind::kLinear)
    origin = Eigen::Vector2d(0.5 * (fan.linear_x_start_px + fan.linear_x_stop_px), fan.origin_y_px);
  *distance_px = std::fabs(n.dot(origin) - c);
  return std::isfinite(*distance_px);
}

namespace {

struct Eval {
  double ssd = std::numeric_limits<double>::infinity(), corr = 0;
  std::size_t n = 0;
};

// Mean squared difference of the z-scored video and (sign * pose)(t + lag) over the overlap.
Eval evaluate(const TemporalSignals& s, const std::vector<double>& pose, double sign, double lag) {
  std::vector<double> v, p;
  v.reserve(s.video.size());
  p.reserve(s.video.size());
  const std::vector<double>& pt = s.pose_t_s;
  for (std::size_t i = 0; i < s.video.size(); ++i) {
    const double t = s.video_t_s[i] + lag;
    if (t < pt.front() || t > pt.back()) continue;
    std::size_t k =
        static_cast<std::size_t>(std::upper_bound(pt.begin(), pt.end(), t) - pt.begin());
    if (k >= pt.size()) k = pt.size() - 1;
    if (k == 0) k = 1;
    const double a = (t - pt[k - 1]) / std::max(pt[k] - pt[k - 1], 1e-12);
    v.push_back(s.video[i]);
    p.push_back(sign * (pose[k - 1] + a * (pose[k] - pose[k - 1])));
  }
  Eval e;
  e.n = v.size();
  if (v.size() < 10) return e;
  auto zscore = [](std::vector<double>& x) {
    double m = 0, q = 0;
    for (double y : x) m += y;
    m /= x.size();
    for (double y : x) q += (y - m) * (y - m);
    const double sd = std::sqrt(q / x.size());
    for (double& y : x) y = sd > 0 ? (y - m) / sd : 0;
  };
  zscore(v);
  zscore(p);
  double ssd = 0, corr = 0;
  for (std::size_t i = 0; i < v.size(); ++i) {
    ssd += (v[i] - p[i]) * (v[i] - p[i]);
    corr += v[i] * p[i];
  }
  e.ssd = ssd / v.size();
  e.corr = corr / v.size();
  return e;
}

}  // namespace

TemporalCalibResult estimate_time_offset(const TemporalSignals& s, const TemporalCalibOptions& o) {
  if (s.video.size() < 20 || s.video.size() != s.video_t_s.size())
    throw std::invalid_argument("temporal calibration: fewer than 20 frames with a bottom line (" +
                                std::to_string(s.video.size()) + ")");
  if (s.pose_t_s.size() < 20 || s.pose_t_s.size() != s.pose_position.size())
    throw std::invalid_argument("temporal calibration: fewer than 20 poses");
  if (!std::is_sorted(s.pose_t_s.begin(), s.pose_t_s.end()))
    throw std::invalid_argument("temporal calibration: pose stamps not in order");
  TemporalCalibResult r;
  // Principal axis of the motion.
  Eigen::Vector3d m = Eigen::Vector3d::Zero();
  for (const auto& p : s.pose_position) m += p;
  m /= static_cast<double>(s.pose_position.size());
  Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
  for (const auto& p : s.pose_position) cov += (p - m) * (p - m).transpose();
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(cov);
  const Eigen::Vector3d axis = es.eigenvectors().col(2);
  r.pose_signal.reserve(s.pose_position.size());
  for (const auto& p : s.pose_position) r.pose_signal.push_back(axis.dot(p - m));
  const auto [pmin, pmax] = std::minmax_element(r.pose_signal.begin(), r.pose_signal.end());
  const auto [vmin, vmax] = std::minmax_element(s.video.begin(), s.video.end());
  r.pose_swing = *pmax - *pmin;
  r.video_swing_px = *vmax - *vmin;
  if (!(r.pose_swing > 0) || !(r.video_swing_px > 0))
    throw std::invalid_argument("temporal calibration: the probe or the line does not move");

  // Coarse search over both signs of the axis.
  double best_lag = 0, best_sign = 1;
  Eval best;
  for (double sign : {1.0, -1.0})
    for (double lag = -o.max_lag_s; lag <= o.max_lag_s + 1e-12; lag += o.coarse_step_s) {
      const Eval e = evaluate(s, r.pose_signal, sign, lag);
      if (e.ssd < best.ssd) {
        best = e;
        best_lag = lag;
        best_sign = sign;
      }
    }
  if (!std::isfinite(best.ssd))
    throw std::invalid_argument("temporal calibration: the video and pose times do not overlap");
  // Fine search around it, then a parabola through the best three.
  const int nf = static_cast<int>(std::ceil(o.coarse_step_s / o.fine_step_s));
  std::vector<double> lags, ssds;
  for (int k = -nf; k <= nf; ++k) {
    const double lag = best_lag + k * o.fine_step_s;
    lags.push_back(lag);
    ssds.push_back(evaluate(s, r.pose_signal, best_sign, lag).ssd);
  }
  const std::size_t i =
      static_cast<std::size_t>(std::min_element(ssds.begin(), ssds.end()) - ssds.begin());
  double lag = lags[i];
  if (i > 0 && i + 1 < ssds.size()) {
    const double a = ssds[i - 1], b = ssds[i], c = ssds[i + 1];
    const double den = a - 2 * b + c;
    if (den > 0) lag += 0.5 * o.fine_step_s * (a - c) / den;
  }
  const Eval e = evaluate(s, r.pose_signal, best_sign, lag);
  r.offset_s = lag;
  r.ssd = e.ssd;
  r.correlation = e.corr;
  r.frames_used = e.n;
  r.poses_used = s.pose_t_s.size();
  if (best_sign < 0)
    for (double& v : r.pose_signal) v = -v;
  if (r.correlation < o.min_correlation)
    r.why = "correlation " + std::to_string(r.correlation) + " < " +
            std::to_string(o.min_correlation) + ": the line does not follow the probe motion";
  else if (std::fabs(r.offset_s) > o.max_lag_s - 2 * o.coarse_step_s)
    r.why = "the offset lies at the edge of the search (+-" + std::to_string(o.max_lag_s) + " s)";
  r.reliable = r.why.empty();
  return r;
}

}  // namespace echosight
