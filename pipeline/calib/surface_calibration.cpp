#include "pipeline/calib/surface_calibration.h"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <map>

#include "pipeline/calib/pose_track.h"
#include "pipeline/geometry/angles.h"

namespace echosight {

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
// Central-difference steps per parameter (s, m, rad, log scale).
// The offset's step spans several pose intervals: interpolating noisy poses over a shorter one
// shows their noise as a velocity.
constexpr double kStep[kCalibParams] = {5e-3, 1e-5, 1e-5, 1e-5, 1e-5, 1e-5, 1e-5, 1e-5};
constexpr double kExcitationStepS = 0.1;  // the offset's excitation: a +-100 ms difference
constexpr double kMinInlierM = 0.3e-3;    // the inlier band is never narrower than +- this
constexpr int kMinPlanePoints = 20;

using Params = std::array<double, kCalibParams>;

std::string fmt(const char* f, double a) {
  char b[96];
  std::snprintf(b, sizeof b, f, a);
  return b;
}

double median_abs(const Eigen::VectorXd& r, const std::vector<char>* mask = nullptr) {
  std::vector<double> v;
  v.reserve(static_cast<std::size_t>(r.size()));
  for (Eigen::Index i = 0; i < r.size(); ++i)
    if (!mask || (*mask)[static_cast<std::size_t>(i)]) v.push_back(std::fabs(r[i]));
  if (v.empty()) return 0;
  const std::size_t k = v.size() / 2;
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(k), v.end());
  return v[k];
}

// The echoes of the usable frames as points of the probe frame, and how to map them to base.
class Problem {
 public:
  const PoseTrack* track = nullptr;
  CalibPrior prior;
  std::vector<double> frame_t;           // capture stamp per used frame
  std::vector<int> point_frame;          // per point: its frame
  std::vector<Eigen::Vector3d> point_q;  // per point: probe coordinates with the prior scale
  std::vector<int> point_group;          // per point: its plane
  int groups = 1;
  std::vector<Eigen::Vector3d> ref_normal;  // per plane: the side its normal keeps
  double t_lo = 0, t_hi = 0;                // pose lookups are clamped into this

  std::size_t size() const { return point_q.size(); }

  void base_points(const Params& x, std::vector<Eigen::Vector3d>* out) const {
    const Eigen::Isometry3d b =
        corrected_probe_to_flange(prior.probe_to_flange, Eigen::Vector3d(x[kRx], x[kRy], x[kRz]),
                                  Eigen::Vector3d(x[kTx], x[kTy], x[kTz]));
    const double s = std::exp(x[kLogScale]);
    std::vector<Eigen::Isometry3d> pose(frame_t.size());
    for (std::size_t f = 0; f < frame_t.size(); ++f) {
      const double t = std::clamp(frame_t[f] + x[kTimeOffset], t_lo, t_hi);
      Eigen::Isometry3d fb;
      if (!track->at(t, &fb, 1e9)) fb.setIdentity();  // cannot happen inside [t_lo, t_hi]
      pose[f] = fb * b;
    }
    out->resize(point_q.size());
    for (std::size_t i = 0; i < point_q.size(); ++i)
      (*out)[i] = pose[static_cast<std::size_t>(point_frame[i])] * (s * point_q[i]);
  }

  // Residual of every point against the plane of its group, the planes fitted to the points
  // in `mask` (a group with too few gets residual 0 for all its points).
  Eigen::VectorXd residuals(const Params& x, const std::vector<char>& mask) const {
    std::vector<Eigen::Vector3d> p;
    base_points(x, &p);
    std::vector<Eigen::Vector3d> sum(static_cast<std::size_t>(groups), Eigen::Vector3d::Zero());
    std::vector<Eigen::Matrix3d> sq(static_cast<std::size_t>(groups), Eigen::Matrix3d::Zero());
    std::vector<int> n(static_cast<std::size_t>(groups), 0);
    for (std::size_t i = 0; i < p.size(); ++i) {
      if (!mask[i]) continue;
      const std::size_t g = static_cast<std::size_t>(point_group[i]);
      sum[g] += p[i];
      sq[g] += p[i] * p[i].transpose();
      ++n[g];
    }
    std::vector<Eigen::Vector3d> c(static_cast<std::size_t>(groups)),
        nrm(static_cast<std::size_t>(groups));
    for (std::size_t g = 0; g < c.size(); ++g) {
      if (n[g] < kMinPlanePoints) {
        nrm[g].setZero();
        continue;
      }
      c[g] = sum[g] / n[g];
      const Eigen::Matrix3d cov = sq[g] / n[g] - c[g] * c[g].transpose();
      Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(cov);
      nrm[g] = es.eigenvectors().col(0);
      if (nrm[g].dot(ref_normal[g]) < 0) nrm[g] = -nrm[g];
    }
    Eigen::VectorXd r(static_cast<Eigen::Index>(p.size()));
    for (std::size_t i = 0; i < p.size(); ++i) {
      const std::size_t g = static_cast<std::size_t>(point_group[i]);
      r[static_cast<Eigen::Index>(i)] = nrm[g].dot(p[i] - c[g]);
    }
    return r;
  }

  // Sets each plane's reference normal to its current fit (the side later fits keep).
  void set_reference_normals(const Params& x, const std::vector<char>& mask) {
    std::vector<Eigen::Vector3d> p;
    base_points(x, &p);
    ref_normal.assign(static_cast<std::size_t>(groups), Eigen::Vector3d::UnitZ());
    std::vector<std::vector<Eigen::Vector3d>> pts(static_cast<std::size_t>(groups));
    for (std::size_t i = 0; i < p.size(); ++i)
      if (mask[i]) pts[static_cast<std::size_t>(point_group[i])].push_back(p[i]);
    for (std::size_t g = 0; g < pts.size(); ++g) {
      if (pts[g].size() < 3) continue;
      Eigen::Vector3d m = Eigen::Vector3d::Zero();
      for (const auto& q : pts[g]) m += q;
      m /= static_cast<double>(pts[g].size());
      Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
      for (const auto& q : pts[g]) cov += (q - m) * (q - m).transpose();
      Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(cov);
      Eigen::Vector3d nn = es.eigenvectors().col(0);
      if (nn.z() < 0) nn = -nn;
      ref_normal[g] = nn;
    }
  }
};

double masked_rms(const Eigen::VectorXd& r, const std::vector<char>& mask) {
  double s = 0;
  std::size_t n = 0;
  for (Eigen::Index i = 0; i < r.size(); ++i)
    if (mask[static_cast<std::size_t>(i)]) {
      s += r[i] * r[i];
      ++n;
    }
  return n ? std::sqrt(s / static_cast<double>(n)) : kInf;
}

// Inliers: within 3 robust sigmas (at least kMinInlierM) of the planes fitted to `mask`.
std::vector<char> select_inliers(const Problem& pr, const Params& x,
                                 const std::vector<char>& mask) {
  const Eigen::VectorXd r = pr.residuals(x, mask);
  const double thr = std::max(kMinInlierM, 3.0 * 1.4826 * median_abs(r));
  std::vector<char> out(pr.size());
  for (std::size_t i = 0; i < out.size(); ++i)
    out[i] = std::fabs(r[static_cast<Eigen::Index>(i)]) <= thr;
  return out;
}

struct Jacobian {
  Eigen::MatrixXd j;             // rows: the inliers, columns: the active parameters
  Eigen::VectorXd r;             // the inliers' residuals
  std::vector<std::size_t> row;  // the point of each row
};

Jacobian jacobian(const Problem& pr, const Params& x, const std::vector<char>& mask,
                  const std::vector<int>& active) {
  Jacobian J;
  for (std::size_t i = 0; i < pr.size(); ++i)
    if (mask[i]) J.row.push_back(i);
  const Eigen::Index n = static_cast<Eigen::Index>(J.row.size());
  J.j.resize(n, static_cast<Eigen::Index>(active.size()));
  const Eigen::VectorXd r0 = pr.residuals(x, mask);
  J.r.resize(n);
  for (Eigen::Index i = 0; i < n; ++i) J.r[i] = r0[static_cast<Eigen::Index>(J.row[i])];
  for (std::size_t a = 0; a < active.size(); ++a) {
    const int k = active[a];
    Params xp = x, xm = x;
    xp[k] += kStep[k];
    xm[k] -= kStep[k];
    const Eigen::VectorXd rp = pr.residuals(xp, mask), rm = pr.residuals(xm, mask);
    for (Eigen::Index i = 0; i < n; ++i) {
      const Eigen::Index p = static_cast<Eigen::Index>(J.row[i]);
      J.j(i, static_cast<Eigen::Index>(a)) = (rp[p] - rm[p]) / (2 * kStep[k]);
    }
  }
  return J;
}

double cost(const Problem& pr, const Params& x, const std::vector<char>& mask) {
  const Eigen::VectorXd r = pr.residuals(x, mask);
  double s = 0;
  for (Eigen::Index i = 0; i < r.size(); ++i)
    if (mask[static_cast<std::size_t>(i)]) s += r[i] * r[i];
  return s;
}

// How far the fit may move each parameter from the prior: a calibration refines the rig's
// calibration, and without a bound a sweep that lacks motion lets the fit collapse the image
// plane onto the surface (every echo coplanar whatever the motion).
struct Bounds {
  Params lo{}, hi{};
  bool inside(const Params& x) const {
    for (int k = 0; k < kCalibParams; ++k)
      if (!(x[k] >= lo[k] && x[k] <= hi[k])) return false;
    return true;
  }
  // Within 5 % of the range of a bound: the fit ran into it.
  bool at_bound(const Params& x, int k) const {
    const double m = 0.05 * (hi[k] - lo[k]);
    return x[k] < lo[k] + m || x[k] > hi[k] - m;
  }
};

// Levenberg-Marquardt over the active parameters (damping on the diagonal of J^T J); steps
// that leave the bounds are refused like steps that raise the cost.
void levenberg_marquardt(const Problem& pr, Params* x, const std::vector<char>& mask,
                         const std::vector<int>& active, int max_iterations, const Bounds& bounds) {
  if (active.empty()) return;
  double c = cost(pr, *x, mask), lambda = 1e-3;
  for (int it = 0; it < max_iterations; ++it) {
    const Jacobian J = jacobian(pr, *x, mask, active);
    const Eigen::MatrixXd h = J.j.transpose() * J.j;
    const Eigen::VectorXd g = J.j.transpose() * J.r;
    const double dmax = std::max(1e-300, h.diagonal().maxCoeff());
    bool improved = false;
    while (lambda < 1e12) {
      Eigen::MatrixXd a = h;
      for (Eigen::Index k = 0; k < a.rows(); ++k)
        a(k, k) += lambda * std::max(h(k, k), 1e-12 * dmax);
      const Eigen::VectorXd d = a.ldlt().solve(-g);
      Params xn = *x;
      for (std::size_t k = 0; k < active.size(); ++k)
        xn[active[k]] += d[static_cast<Eigen::Index>(k)];
      const double cn = bounds.inside(xn) ? cost(pr, xn, mask) : kInf;
      if (std::isfinite(cn) && cn < c) {
        const double gain = (c - cn) / std::max(c, 1e-300);
        *x = xn;
        c = cn;
        lambda = std::max(1e-9, lambda / 3);
        improved = true;
        if (gain < 1e-10) return;
        break;
      }
      lambda *= 4;
    }
    if (!improved) return;
  }
}

// Coarse search of the time offset (other parameters held): the offset with the smallest
// median distance to the planes.
double coarse_time_search(const Problem& pr, Params x, double half_range,
                          const std::vector<char>& mask) {
  const double centre = x[kTimeOffset];
  double best = centre, best_score = kInf;
  for (double dt = -half_range; dt <= half_range + 1e-12; dt += 0.002) {
    x[kTimeOffset] = centre + dt;
    const double s = median_abs(pr.residuals(x, mask), &mask);
    if (s < best_score) {
      best_score = s;
      best = x[kTimeOffset];
    }
  }
  return best;
}

std::string param_label(int k) { return calib_param_name(k); }

struct Analysis {
  std::array<double, kCalibParams> sigma{};
  std::vector<std::string> weak;
};

// Sigmas of the active parameters at x: the larger of the white-noise and the frame-clustered
// sandwich covariance; parameters in a (numerically) null direction get +inf.
Analysis analyse(const Problem& pr, const Params& x, const std::vector<char>& mask,
                 const std::vector<int>& active) {
  Analysis an;
  an.sigma.fill(kInf);
  if (active.empty()) return an;
  const Jacobian J = jacobian(pr, x, mask, active);
  const Eigen::Index m = static_cast<Eigen::Index>(active.size());
  const Eigen::MatrixXd h = J.j.transpose() * J.j;
  Eigen::VectorXd dscale(m);
  for (Eigen::Index k = 0; k < m; ++k) dscale[k] = h(k, k) > 0 ? 1.0 / std::sqrt(h(k, k)) : 0.0;
  const Eigen::MatrixXd hn = dscale.asDiagonal() * h * dscale.asDiagonal();
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(hn);
  const double lmax = std::max(1e-300, es.eigenvalues().maxCoeff());
  Eigen::MatrixXd pinv = Eigen::MatrixXd::Zero(m, m);
  std::vector<bool> null_param(static_cast<std::size_t>(m), false);
  for (Eigen::Index e = 0; e < m; ++e) {
    const double l = es.eigenvalues()[e];
    const Eigen::VectorXd v = es.eigenvectors().col(e);
    if (l > 1e-9 * lmax) {
      pinv += v * v.transpose() / l;
      continue;
    }
    std::string s;
    for (Eigen::Index k = 0; k < m; ++k) {
      if (std::fabs(v[k]) > 0.2) null_param[static_cast<std::size_t>(k)] = true;
      if (std::fabs(v[k]) < 0.1) continue;
      char b[48];
      std::snprintf(b, sizeof b, "%s%.2f %s", s.empty() ? "" : (v[k] < 0 ? " - " : " + "),
                    s.empty() ? v[k] : std::fabs(v[k]),
                    param_label(active[static_cast<std::size_t>(k)]).c_str());
      s += b;
    }
    an.weak.push_back(s);
  }
  for (Eigen::Index k = 0; k < m; ++k)
    if (h(k, k) <= 0) null_param[static_cast<std::size_t>(k)] = true;
  // White noise.
  const double n = static_cast<double>(J.r.size());
  const double dof = std::max(1.0, n - static_cast<double>(m) - 3.0 * pr.groups);
  const double s2 = J.r.squaredNorm() / dof;
  const Eigen::MatrixXd cov_white = s2 * (dscale.asDiagonal() * pinv * dscale.asDiagonal());
  // Sandwich estimates clustered by frame (the echoes of a frame share its pose error and
  // speckle) and, with enough planes, by plane (the echoes of a cell share its misfit: a
  // surface that is not flat over a cell biases every pass that sees it).
  const Eigen::MatrixXd bread = dscale.asDiagonal() * pinv * dscale.asDiagonal();
  auto clustered = [&](auto cluster_of) {
    std::map<int, Eigen::VectorXd> gc;
    for (Eigen::Index i = 0; i < J.j.rows(); ++i) {
      const int c = cluster_of(J.row[static_cast<std::size_t>(i)]);
      auto it = gc.find(c);
      if (it == gc.end()) it = gc.emplace(c, Eigen::VectorXd::Zero(m)).first;
      it->second += J.j.row(i).transpose() * J.r[i];
    }
    Eigen::MatrixXd meat = Eigen::MatrixXd::Zero(m, m);
    for (const auto& [c, g] : gc) meat += g * g.transpose();
    const double nc = static_cast<double>(gc.size());
    if (nc > m + 1) meat *= nc / (nc - static_cast<double>(m));
    return Eigen::MatrixXd(bread * meat * bread);
  };
  const Eigen::MatrixXd cov_frame = clustered([&](std::size_t i) { return pr.point_frame[i]; });
  Eigen::MatrixXd cov_plane = Eigen::MatrixXd::Zero(m, m);
  if (pr.groups >= 20) cov_plane = clustered([&](std::size_t i) { return pr.point_group[i]; });
  for (Eigen::Index k = 0; k < m; ++k) {
    const int p = active[static_cast<std::size_t>(k)];
    an.sigma[p] =
        null_param[static_cast<std::size_t>(k)]
            ? kInf
            : std::sqrt(std::max({cov_white(k, k), cov_frame(k, k), cov_plane(k, k), 0.0}));
  }
  return an;
}

// How fast the echoes move along their surface's normal (m/s, rms over the inliers), from a
// +-100 ms difference of the offset (smooth against the poses' noise): a time offset shows
// only through this motion; a sweep parallel to a flat bottom has none.
double time_excitation(const Problem& pr, const Params& x, const std::vector<char>& mask) {
  Params xp = x, xm = x;
  xp[kTimeOffset] += kExcitationStepS;
  xm[kTimeOffset] -= kExcitationStepS;
  const Eigen::VectorXd rp = pr.residuals(xp, mask), rm = pr.residuals(xm, mask);
  double s = 0;
  std::size_t n = 0;
  for (std::size_t i = 0; i < mask.size(); ++i)
    if (mask[i]) {
      const double v = (rp[static_cast<Eigen::Index>(i)] - rm[static_cast<Eigen::Index>(i)]) /
                       (2 * kExcitationStepS);
      s += v * v;
      ++n;
    }
  return n ? std::sqrt(s / static_cast<double>(n)) : 0.0;
}

double tolerance(const SurfaceCalibOptions& o, int k) {
  if (k == kTimeOffset) return o.max_sigma_time_s;
  if (k >= kTx && k <= kTz) return o.max_sigma_m;
  if (k >= kRx && k <= kRz) return o.max_sigma_rad;
  return o.max_sigma_log_scale;
}

}  // namespace

const char* calib_param_name(int k) {
  static const char* const kNames[kCalibParams] = {"time_offset", "tx", "ty", "tz",
                                                   "rx",          "ry", "rz", "scale"};
  return k >= 0 && k < kCalibParams ? kNames[k] : "?";
}

const char* calib_param_motion(int k) {
  switch (k) {
    case kTimeOffset:
      return "move the probe up and down over the bottom, or rock it (passes parallel to a flat "
             "bottom do not show a time offset)";
    case kTx:
      return "tilt the probe in its image plane (about its elevation axis, probe y) by 10-20 "
             "degrees each way";
    case kTy:
      return "tilt the probe out of its image plane (about its lateral axis, probe x) by 10-20 "
             "degrees each way: tilt about a second axis";
    case kTz:
      return "tilt the probe by 15 degrees or more (a level probe cannot tell its depth offset "
             "from the bottom's height)";
    case kRx:
      return "tilt the probe out of its image plane (about probe x) while the bottom is in view";
    case kRy:
      return "make passes in several directions (turn the probe about the vertical between "
             "passes) or side by side, or tilt it in its image plane";
    case kRz:
      return "tilt the probe out of its image plane (about probe x): tilt about a second axis";
    case kLogScale:
      return "move the probe up and down (the bottom's depth in the image must change)";
    default:
      return "";
  }
}

Eigen::Isometry3d corrected_probe_to_flange(const Eigen::Isometry3d& prior,
                                            const Eigen::Vector3d& rv, const Eigen::Vector3d& t) {
  Eigen::Isometry3d e = Eigen::Isometry3d::Identity();
  const double a = rv.norm();
  if (a > 0) e.linear() = Eigen::AngleAxisd(a, rv / a).toRotationMatrix();
  e.translation() = t;
  return prior * e;
}

SurfaceCalibResult calibrate_from_surface(const SweepRecord& rec, const CalibPrior& prior,
                                          const SurfaceCalibOptions& o) {
  SurfaceCalibResult res;
  res.estimated = o.estimate;
  res.value.fill(0);
  res.value[kTimeOffset] = prior.time_offset_s;
  res.sigma.fill(kInf);
  res.time_offset_s = prior.time_offset_s;
  res.probe_to_flange = prior.probe_to_flange;
  auto say = [&](const std::string& s) {
    if (o.progress) o.progress(s);
  };

  const PoseTrack track(rec.poses);
  res.position_spread_m = track.position_spread_m();
  res.rotation_spread_rad = track.rotation_spread_rad();
  if (track.size() < 10) {
    res.why = "no poses: the pose source delivered " + std::to_string(track.size()) +
              " usable poses (at least 10 needed)";
    return res;
  }
  if (res.position_spread_m < o.min_position_spread_m &&
      res.rotation_spread_rad < o.min_rotation_spread_rad) {
    res.why = "the poses never move: every pose lies within " +
              fmt("%.2f mm", 1e3 * res.position_spread_m) + " and " +
              fmt("%.2f degrees", res.rotation_spread_rad / kDeg) +
              " of the others; sweep the probe over the bottom (passes in several directions, "
              "tilts about two axes, up and down)";
    return res;
  }

  // Usable frames: enough echoes, a pose for every offset the search may try.
  Problem pr;
  pr.track = &track;
  pr.prior = prior;
  const double margin = o.time_search_s + 0.1;
  pr.t_lo = track.first_s();
  pr.t_hi = track.last_s();
  std::size_t with_echoes = 0;
  for (const RecordedFrame& f : rec.frames) {
    if (static_cast<int>(f.echo.size()) < o.min_echoes_per_frame) continue;
    ++with_echoes;
    const double t = f.t_s + prior.time_offset_s;
    Eigen::Isometry3d dummy;
    if (t - margin < track.first_s() || t + margin > track.last_s() || !track.at(t, &dummy, 0.25))
      continue;
    const int fi = static_cast<int>(pr.frame_t.size());
    pr.frame_t.push_back(f.t_s);
    for (const Eigen::Vector2f& u : f.echo) {
      pr.point_frame.push_back(fi);
      pr.point_q.push_back(prior.image_to_probe * Eigen::Vector3d(u.x(), u.y(), 0.0));
    }
  }
  res.frames_used = pr.frame_t.size();
  res.points_used = pr.size();
  if (static_cast<int>(with_echoes) < o.min_frames) {
    res.why = "no static surface: " + std::to_string(with_echoes) + " of " +
              std::to_string(rec.frames.size()) + " frames show at least " +
              std::to_string(o.min_echoes_per_frame) +
              " echoes (the bottom must lie within the fan's depth, and the echo filter's "
              "threshold below its echo)";
    return res;
  }
  if (static_cast<int>(pr.frame_t.size()) < o.min_frames) {
    res.why =
        "the frames and the poses hardly overlap in time: " + std::to_string(pr.frame_t.size()) +
        " frames have poses around them (frame stamps " + fmt("%.2f", rec.frames.front().t_s) +
        ".." + fmt("%.2f s", rec.frames.back().t_s) + ", poses " + fmt("%.2f", track.first_s()) +
        ".." + fmt("%.2f s", track.last_s()) + "): are both on one clock?";
    return res;
  }

  Params x0{};
  x0[kTimeOffset] = prior.time_offset_s;
  std::vector<char> all(pr.size(), 1);
  // Planes: one, or one per xy cell of the points at the prior.
  pr.point_group.assign(pr.size(), 0);
  if (o.cell_m > 0) {
    std::vector<Eigen::Vector3d> p;
    pr.base_points(x0, &p);
    std::map<std::pair<long, long>, int> cell;
    for (std::size_t i = 0; i < p.size(); ++i) {
      const std::pair<long, long> key{static_cast<long>(std::floor(p[i].x() / o.cell_m)),
                                      static_cast<long>(std::floor(p[i].y() / o.cell_m))};
      auto it = cell.find(key);
      if (it == cell.end()) it = cell.emplace(key, static_cast<int>(cell.size())).first;
      pr.point_group[i] = it->second;
    }
    pr.groups = static_cast<int>(cell.size());
  }
  res.planes = static_cast<std::size_t>(pr.groups);
  pr.set_reference_normals(x0, all);

  // The prior's own thickness (the --check figure): its inliers, planes refitted.
  std::vector<char> mask = all;
  for (int round = 0; round < 3; ++round) mask = select_inliers(pr, x0, mask);
  res.rms_prior_m = masked_rms(pr.residuals(x0, mask), mask);
  say("prior: surface thickness (rms) " + fmt("%.3f mm", 1e3 * res.rms_prior_m) + " over " +
      std::to_string(pr.size()) + " echoes of " + std::to_string(pr.frame_t.size()) + " frames");

  Bounds bounds;
  bounds.lo[kTimeOffset] = x0[kTimeOffset] - o.time_search_s - 0.05;
  bounds.hi[kTimeOffset] = x0[kTimeOffset] + o.time_search_s + 0.05;
  for (int k = kTx; k <= kTz; ++k)
    bounds.lo[k] = -o.max_correction_m, bounds.hi[k] = o.max_correction_m;
  for (int k = kRx; k <= kRz; ++k)
    bounds.lo[k] = -o.max_correction_rad, bounds.hi[k] = o.max_correction_rad;
  bounds.lo[kLogScale] = -o.max_log_scale;
  bounds.hi[kLogScale] = o.max_log_scale;
  std::vector<int> active;
  for (int k = 0; k < kCalibParams; ++k)
    if (o.estimate[static_cast<std::size_t>(k)]) active.push_back(k);
  Params x = x0;
  Analysis an;
  for (int pass = 0; pass <= kCalibParams; ++pass) {
    x = x0;  // every pass from the prior, the dropped parameters held there
    mask = all;
    const bool time_active = std::find(active.begin(), active.end(), kTimeOffset) != active.end();
    if (time_active && o.time_search_s > 0) {
      x[kTimeOffset] = coarse_time_search(pr, x, o.time_search_s, mask);
      say("coarse time offset " + fmt("%.1f ms", 1e3 * x[kTimeOffset]));
    }
    for (int round = 0; round < 4; ++round) {
      levenberg_marquardt(pr, &x, mask, active, o.max_iterations, bounds);
      pr.set_reference_normals(x, mask);
      mask = select_inliers(pr, x, mask);
      say("round " + std::to_string(round + 1) + ": thickness " +
          fmt("%.3f mm", 1e3 * masked_rms(pr.residuals(x, mask), mask)));
    }
    levenberg_marquardt(pr, &x, mask, active, o.max_iterations, bounds);
    an = analyse(pr, x, mask, active);
    // Drop every parameter in a null direction and the worst of the others beyond its
    // tolerance (one at a time: it may be what made the others look unconstrained).
    int worst = -1;
    double worst_ratio = 1.0;
    for (int k : active) {
      if (bounds.at_bound(x, k)) an.sigma[k] = kInf;  // ran into its bound: not a measurement
      if (k == kTimeOffset && time_excitation(pr, x, mask) < o.min_time_excitation_mps) {
        say("the echoes hardly move along the surface normal: " +
            fmt("%.2f mm/s", 1e3 * time_excitation(pr, x, mask)));
        an.sigma[k] = kInf;
      }
      const double ratio = an.sigma[k] / tolerance(o, k);
      if (std::isfinite(ratio) && ratio > worst_ratio) {
        worst_ratio = ratio;
        worst = k;
      }
    }
    std::vector<int> keep;
    for (int k : active)
      if (std::isfinite(an.sigma[k]) && k != worst)
        keep.push_back(k);
      else
        say(std::string("not constrained by this sweep: ") + calib_param_name(k) +
            (std::isfinite(an.sigma[k]) ? " (sigma " + fmt("%.3g", an.sigma[k]) + ")" : ""));
    if (pass == 0) res.weak_directions = an.weak;
    if (keep.size() == active.size()) break;
    active = keep;
    if (active.empty()) break;
  }
  const Eigen::VectorXd r = pr.residuals(x, mask);
  res.rms_m = masked_rms(r, mask);
  res.inlier_share = static_cast<double>(std::count(mask.begin(), mask.end(), 1)) /
                     std::max<std::size_t>(1, mask.size());
  for (int k = 0; k < kCalibParams; ++k) {
    const bool on = std::find(active.begin(), active.end(), k) != active.end();
    res.constrained[static_cast<std::size_t>(k)] = on;
    res.value[static_cast<std::size_t>(k)] = on ? x[k] : x0[k];
    res.sigma[static_cast<std::size_t>(k)] = on ? an.sigma[k] : kInf;
    if (o.estimate[static_cast<std::size_t>(k)] && !on)
      res.advice.push_back(std::string(calib_param_name(k)) + ": " + calib_param_motion(k));
  }
  res.time_offset_s = res.value[kTimeOffset];
  res.probe_to_flange = corrected_probe_to_flange(
      prior.probe_to_flange, Eigen::Vector3d(res.value[kRx], res.value[kRy], res.value[kRz]),
      Eigen::Vector3d(res.value[kTx], res.value[kTy], res.value[kTz]));
  res.scale = std::exp(res.value[kLogScale]);

  if (res.rms_m > o.max_surface_rms_m || res.inlier_share < o.min_inlier_share) {
    res.why = "no static surface: after the fit the echoes lie " + fmt("%.2f mm", 1e3 * res.rms_m) +
              " (rms) from their surface, " + fmt("%.0f %%", 100 * res.inlier_share) +
              " of them on it (needs at most " + fmt("%.2f mm", 1e3 * o.max_surface_rms_m) +
              " and " + fmt("%.0f %%", 100 * o.min_inlier_share) +
              "): the scene is not a static surface that is flat over the " +
              (o.cell_m > 0 ? fmt("%.0f mm cells", 1e3 * o.cell_m) : std::string("whole sweep")) +
              "; scan a flat bottom (or, with smaller cells, a static scene) from several "
              "directions";
    return res;
  }
  if (!res.advice.empty()) {
    std::string names;
    for (int k = 0; k < kCalibParams; ++k)
      if (o.estimate[static_cast<std::size_t>(k)] && !res.constrained[static_cast<std::size_t>(k)])
        names += std::string(names.empty() ? "" : ", ") + calib_param_name(k);
    res.why = "the recorded motion cannot constrain " + names +
              " (held at the configured values); the sweep needs more motion";
    return res;
  }
  if (active.empty()) {
    res.why = "no parameter to estimate";
    return res;
  }
  res.reliable = true;
  return res;
}

}  // namespace echosight
