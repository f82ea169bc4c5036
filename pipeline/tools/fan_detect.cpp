#include "pipeline/tools/fan_detect.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <opencv2/imgproc.hpp>
#include <optional>
#include <random>
#include <sstream>
#include <stdexcept>

#include "pipeline/geometry/angles.h"
#include "pipeline/imageio/opencv_io.h"
#include "pipeline/sources/mha_sequence.h"

namespace echosight {

namespace {

constexpr double kInlierTolPx = 1.0;   // staircase midpoints lie within 0.5 px of a true edge
constexpr double kRunGapPx = 6.0;      // a gap this long along a line splits it into two edges
constexpr int kMaxLines = 6;           // sides + chords of arcs (+ top/bottom of a linear fan)
constexpr double kMinIou = 0.9;        // fan mask vs content, below which there is no fan
constexpr double kMinSideShare = 0.5;  // a side's edge covers >= this share of its visible beam

struct Pt {
  double x, y;
};

struct Line {
  double nx = 0, ny = 1, c = 0;  // nx*x + ny*y = c, unit normal
  double dist(const Pt& p) const { return nx * p.x + ny * p.y - c; }
  double along(const Pt& p) const { return -ny * p.x + nx * p.y; }  // coordinate along dir
  double dir_x() const { return -ny; }
  double dir_y() const { return nx; }
};

struct Segment {
  Line line;
  std::vector<int> idx;   // edge points on it
  double t0 = 0, t1 = 0;  // extent along the line
  double rms = 0;
  Pt at(double t) const {  // point of the line at coordinate t
    return {line.nx * line.c + line.dir_x() * t, line.ny * line.c + line.dir_y() * t};
  }
};

// Total least squares: the line through the centroid along the principal axis.
Line fit_tls(const std::vector<Pt>& pts, const std::vector<int>& idx) {
  double mx = 0, my = 0;
  for (int i : idx) mx += pts[i].x, my += pts[i].y;
  mx /= idx.size();
  my /= idx.size();
  double sxx = 0, sxy = 0, syy = 0;
  for (int i : idx) {
    const double dx = pts[i].x - mx, dy = pts[i].y - my;
    sxx += dx * dx, sxy += dx * dy, syy += dy * dy;
  }
  const double th = 0.5 * std::atan2(2 * sxy, sxx - syy);  // direction of largest spread
  Line l;
  l.nx = -std::sin(th);
  l.ny = std::cos(th);
  l.c = l.nx * mx + l.ny * my;
  return l;
}

std::vector<int> inliers(const std::vector<Pt>& pts, const std::vector<int>& pool, const Line& l,
                         double tol) {
  std::vector<int> out;
  for (int i : pool)
    if (std::fabs(l.dist(pts[i])) <= tol) out.push_back(i);
  return out;
}

// The longest gap-free run of idx along l (collinear edges elsewhere are other edges).
std::vector<int> longest_run(const std::vector<Pt>& pts, std::vector<int> idx, const Line& l) {
  std::sort(idx.begin(), idx.end(),
            [&](int a, int b) { return l.along(pts[a]) < l.along(pts[b]); });
  std::size_t best_b = 0, best_e = 0, b = 0;
  for (std::size_t k = 1; k <= idx.size(); ++k) {
    if (k == idx.size() || l.along(pts[idx[k]]) - l.along(pts[idx[k - 1]]) > kRunGapPx) {
      if (k - b > best_e - best_b) best_b = b, best_e = k;
      b = k;
    }
  }
  return std::vector<int>(idx.begin() + best_b, idx.begin() + best_e);
}

// Sequential RANSAC for one line among the unused points.
std::optional<Segment> find_line(const std::vector<Pt>& pts, const std::vector<char>& used,
                                 std::mt19937& rng, int min_points) {
  std::vector<int> pool;
  for (int i = 0; i < static_cast<int>(pts.size()); ++i)
    if (!used[i]) pool.push_back(i);
  if (static_cast<int>(pool.size()) < min_points) return std::nullopt;
  std::uniform_int_distribution<std::size_t> pick(0, pool.size() - 1);
  Line best;
  int best_count = 0;
  for (int it = 0; it < 3000; ++it) {
    const Pt& a = pts[pool[pick(rng)]];
    const Pt& b = pts[pool[pick(rng)]];
    const double dx = b.x - a.x, dy = b.y - a.y, len = std::hypot(dx, dy);
    if (len < 20) continue;
    Line l;
    l.nx = -dy / len;
    l.ny = dx / len;
    l.c = l.nx * a.x + l.ny * a.y;
    int count = 0;
    for (int i : pool) count += std::fabs(l.dist(pts[i])) <= kInlierTolPx;
    if (count > best_count) best_count = count, best = l;
  }
  if (best_count < min_points) return std::nullopt;
  Segment s;
  s.line = best;
  for (int iter = 0; iter < 3; ++iter) {
    s.idx = longest_run(pts, inliers(pts, pool, s.line, kInlierTolPx), s.line);
    if (static_cast<int>(s.idx.size()) < min_points) return std::nullopt;
    s.line = fit_tls(pts, s.idx);
  }
  s.idx = longest_run(pts, inliers(pts, pool, s.line, kInlierTolPx), s.line);
  if (static_cast<int>(s.idx.size()) < min_points) return std::nullopt;
  double ss = 0;
  s.t0 = s.t1 = s.line.along(pts[s.idx[0]]);
  for (int i : s.idx) {
    ss += s.line.dist(pts[i]) * s.line.dist(pts[i]);
    s.t0 = std::min(s.t0, s.line.along(pts[i]));
    s.t1 = std::max(s.t1, s.line.along(pts[i]));
  }
  s.rms = std::sqrt(ss / s.idx.size());
  return s;
}

FanEdgeFit edge_fit(const Segment& s) {
  FanEdgeFit f;
  f.normal_x = s.line.nx;
  f.normal_y = s.line.ny;
  f.offset = s.line.c;
  f.points = static_cast<int>(s.idx.size());
  f.length_px = s.t1 - s.t0;
  f.rms_px = s.rms;
  return f;
}

double median(std::vector<double> v) {
  if (v.empty()) return 0;
  const auto mid = v.begin() + v.size() / 2;
  std::nth_element(v.begin(), mid, v.end());
  return *mid;
}

struct Candidate {
  FanDetection d;
  bool ok = false;
};

struct Context {
  const cv::Mat& mask;  // CV_8U 0/255
  const std::vector<Pt>& edges;
  std::vector<Pt> content;  // content pixel centres (subsampled for speed)
  double cx = 0, cy = 0;    // content centroid
  cv::Rect bbox;
};

void set_clip(const Context& ctx, FanGeometry* f) {
  f->image_width = ctx.mask.cols;
  f->image_height = ctx.mask.rows;
  f->clip_x = ctx.bbox.x;
  f->clip_y = ctx.bbox.y;
  f->clip_w = ctx.bbox.width;
  f->clip_h = ctx.bbox.height;
}

// Length of the beam at angle a from p, between radii r0 and r1, that lies inside the image
// (pixel centres span [0, w-1] x [0, h-1]); Liang-Barsky clipping.
double visible_length(const cv::Mat& img, const Pt& p, double a, double r0, double r1) {
  const double d[2] = {std::sin(a), std::cos(a)};
  const double o[2] = {p.x, p.y};
  const double hi[2] = {img.cols - 1.0, img.rows - 1.0};
  double lo_r = r0, hi_r = r1;
  for (int k = 0; k < 2; ++k) {
    if (std::fabs(d[k]) < 1e-12) {
      if (o[k] < 0 || o[k] > hi[k]) return 0;
      continue;
    }
    double ra = (0 - o[k]) / d[k], rb = (hi[k] - o[k]) / d[k];
    if (ra > rb) std::swap(ra, rb);
    lo_r = std::max(lo_r, ra);
    hi_r = std::min(hi_r, rb);
  }
  return std::max(0.0, hi_r - lo_r);
}

// Convex fan from two sides: apex = intersection; the radii from the arcs' edge points.
Candidate complete_convex(const Context& ctx, const Segment& a, const Segment& b) {
  Candidate out;
  const double det = a.line.nx * b.line.ny - a.line.ny * b.line.nx;
  if (std::fabs(det) < std::sin(2 * kDeg)) return out;  // parallel: not a convex fan
  const Pt p{(a.line.c * b.line.ny - b.line.c * a.line.ny) / det,
             (a.line.nx * b.line.c - b.line.nx * a.line.c) / det};
  double ang[2];
  const Segment* sides[2] = {&a, &b};
  for (int k = 0; k < 2; ++k) {
    const Segment& s = *sides[k];
    Pt e0 = s.at(s.t0), e1 = s.at(s.t1);
    if (std::hypot(e0.x - p.x, e0.y - p.y) > std::hypot(e1.x - p.x, e1.y - p.y)) std::swap(e0, e1);
    const double ux = e1.x - p.x, uy = e1.y - p.y, ul = std::hypot(ux, uy);
    if (ul < 1) return out;
    // The side must be a ray from the apex, not pass through it.
    if ((e0.x - p.x) * ux / ul + (e0.y - p.y) * uy / ul < -3) return out;
    ang[k] = std::atan2(ux, uy);
  }
  const double amin = std::min(ang[0], ang[1]), amax = std::max(ang[0], ang[1]);
  const double acentroid = std::atan2(ctx.cx - p.x, ctx.cy - p.y);
  if (!(acentroid > amin && acentroid < amax) || amax - amin > kPi) return out;
  // The probe is at the top (PLUS "MF" orientation): beams head down or sideways, never up.
  if (amin < -kPi / 2 - kDeg || amax > kPi / 2 + kDeg) return out;

  FanDetection& d = out.d;
  FanGeometry& f = d.fan;
  f.kind = FanGeometry::Kind::kConvex;
  f.origin_x_px = p.x;
  f.origin_y_px = p.y;
  f.angle_min_rad = amin;
  f.angle_max_rad = amax;
  f.linear_x_start_px = f.linear_x_stop_px = 0;
  set_clip(ctx, &f);

  // Coarse radii from the content pixels inside the sector, then the arcs' edge points.
  std::vector<double> r;
  for (const Pt& q : ctx.content) {
    const double aq = std::atan2(q.x - p.x, q.y - p.y);
    if (aq >= amin && aq <= amax) r.push_back(std::hypot(q.x - p.x, q.y - p.y));
  }
  if (r.size() < 50) return out;
  std::sort(r.begin(), r.end());
  const double r_lo = r[r.size() / 1000], r_hi = r[r.size() - 1 - r.size() / 1000];
  const double margin = 1.0 * kDeg;  // keep the corners (side meets arc) out of the arc fit
  std::vector<double> inner, outer;
  for (const Pt& q : ctx.edges) {
    const double aq = std::atan2(q.x - p.x, q.y - p.y);
    if (aq < amin + margin || aq > amax - margin) continue;
    const double rq = std::hypot(q.x - p.x, q.y - p.y);
    if (std::fabs(rq - r_lo) < 6) inner.push_back(rq);
    if (std::fabs(rq - r_hi) < 6) outer.push_back(rq);
  }
  // Too few points: that arc is outside the image (cut by its border); use the content extent.
  constexpr std::size_t kMinArc = 10;
  f.radius_start_px = inner.size() >= kMinArc ? median(inner) : std::max(0.0, r.front() - 0.5);
  f.radius_stop_px = outer.size() >= kMinArc ? median(outer) : r.back() + 0.5;
  auto rms = [](const std::vector<double>& v, double m) {
    double ss = 0;
    for (double x : v) ss += (x - m) * (x - m);
    return v.empty() ? 0.0 : std::sqrt(ss / v.size());
  };
  d.inner_arc_points = inner.size() >= kMinArc ? static_cast<int>(inner.size()) : 0;
  d.outer_arc_points = outer.size() >= kMinArc ? static_cast<int>(outer.size()) : 0;
  d.inner_arc_rms_px = d.inner_arc_points ? rms(inner, f.radius_start_px) : 0;
  d.outer_arc_rms_px = d.outer_arc_points ? rms(outer, f.radius_stop_px) : 0;
  // Each side must run along most of its beam's visible length; two short chords of some
  // other outline (a disc) meet somewhere too, but their "fan" is not what the content shows.
  for (int k = 0; k < 2; ++k) {
    const double visible = visible_length(ctx.mask, p, ang[k], f.radius_start_px, f.radius_stop_px);
    if (visible > 20 && sides[k]->t1 - sides[k]->t0 < kMinSideShare * visible) return out;
  }
  const bool a_left = ang[0] < ang[1];
  d.left = edge_fit(a_left ? a : b);
  d.right = edge_fit(a_left ? b : a);
  out.ok = f.validate().empty();
  return out;
}

// Linear fan from two parallel vertical sides; top and bottom from the content columns.
Candidate complete_linear(const Context& ctx, const Segment& a, const Segment& b) {
  Candidate out;
  const double vert = std::sin(3 * kDeg);
  if (std::fabs(a.line.dir_x()) > vert || std::fabs(b.line.dir_x()) > vert) return out;
  if (std::fabs(a.line.nx * b.line.ny - a.line.ny * b.line.nx) > std::sin(1 * kDeg)) return out;
  auto x_at = [&](const Line& l, double y) { return (l.c - l.ny * y) / l.nx; };
  double xa = x_at(a.line, ctx.cy), xb = x_at(b.line, ctx.cy);
  const bool a_left = xa < xb;
  if (!a_left) std::swap(xa, xb);
  if (xb - xa < 10 || ctx.cx < xa || ctx.cx > xb) return out;
  std::vector<double> top, bottom;
  const cv::Mat& m = ctx.mask;
  for (int x = std::max(0, static_cast<int>(std::ceil(xa + 2)));
       x <= std::min(m.cols - 1, static_cast<int>(std::floor(xb - 2))); ++x) {
    int y0 = -1, y1 = -1;
    for (int y = 0; y < m.rows; ++y)
      if (m.at<std::uint8_t>(y, x)) {
        if (y0 < 0) y0 = y;
        y1 = y;
      }
    if (y0 >= 0) top.push_back(y0 - 0.5), bottom.push_back(y1 + 0.5);
  }
  if (top.empty()) return out;
  FanDetection& d = out.d;
  FanGeometry& f = d.fan;
  f.kind = FanGeometry::Kind::kLinear;
  f.linear_x_start_px = xa;
  f.linear_x_stop_px = xb;
  f.origin_x_px = 0.5 * (xa + xb);
  f.origin_y_px = std::max(-0.5, median(top));
  f.radius_start_px = 0;
  f.radius_stop_px = median(bottom) - f.origin_y_px;
  f.angle_min_rad = f.angle_max_rad = 0;
  set_clip(ctx, &f);
  const double depth = std::min(f.radius_stop_px, m.rows - 0.5 - f.origin_y_px);
  if (a.t1 - a.t0 < kMinSideShare * depth || b.t1 - b.t0 < kMinSideShare * depth) return out;
  d.left = edge_fit(a_left ? a : b);
  d.right = edge_fit(a_left ? b : a);
  out.ok = f.validate().empty();
  return out;
}

// Agreement of a fan's mask with the content, on every `step`-th pixel.
void score(const cv::Mat& mask, int step, FanDetection* d) {
  std::size_t both = 0, fan = 0, content = 0;
  for (int y = 0; y < mask.rows; y += step) {
    const std::uint8_t* row = mask.ptr<std::uint8_t>(y);
    for (int x = 0; x < mask.cols; x += step) {
      const bool c = row[x] != 0, f = d->fan.contains(x, y);
      both += c && f;
      fan += f;
      content += c;
    }
  }
  d->coverage = content ? static_cast<double>(both) / content : 0;
  d->precision = fan ? static_cast<double>(both) / fan : 0;
  const std::size_t uni = fan + content - both;
  d->iou = uni ? static_cast<double>(both) / uni : 0;
}

std::string fmt(const char* f, double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, f, v);
  return buf;
}

}  // namespace

cv::Mat fan_max_image(const std::vector<cv::Mat>& frames) {
  if (frames.empty()) throw std::runtime_error("fan-detect: no frames");
  cv::Mat max;
  for (std::size_t i = 0; i < frames.size(); ++i) {
    const cv::Mat& f = frames[i];
    if (f.empty() || f.depth() != CV_8U ||
        (f.channels() != 1 && f.channels() != 3 && f.channels() != 4))
      throw std::runtime_error("fan-detect: frame " + std::to_string(i) +
                               " is not an 8-bit grey, BGR or BGRA image");
    cv::Mat grey;
    if (f.channels() == 1)
      grey = f;
    else
      cv::cvtColor(f, grey, f.channels() == 3 ? cv::COLOR_BGR2GRAY : cv::COLOR_BGRA2GRAY);
    if (max.empty()) {
      max = grey.clone();
    } else {
      if (grey.size() != max.size())
        throw std::runtime_error("fan-detect: frame " + std::to_string(i) + " is " +
                                 std::to_string(grey.cols) + "x" + std::to_string(grey.rows) +
                                 ", frame 0 is " + std::to_string(max.cols) + "x" +
                                 std::to_string(max.rows));
      cv::max(max, grey, max);
    }
  }
  return max;
}

cv::Mat fan_content_mask(const cv::Mat& max_image, int threshold, int* background,
                         int* threshold_used) {
  CV_Assert(max_image.type() == CV_8UC1);
  // The surround is black (or nearly): the histogram peak among the dark levels.
  std::size_t hist[256] = {};
  for (int y = 0; y < max_image.rows; ++y) {
    const std::uint8_t* row = max_image.ptr<std::uint8_t>(y);
    for (int x = 0; x < max_image.cols; ++x) ++hist[row[x]];
  }
  int bg = 0;
  for (int v = 1; v <= 48; ++v)
    if (hist[v] > hist[bg]) bg = v;
  const std::size_t total = max_image.total();
  if (threshold <= 0) {
    if (hist[bg] * 50 < total)
      throw std::runtime_error(
          "fan-detect: no dark surround (fewer than 2% of the pixels share a dark level); "
          "the fan cannot be told from the background (try --threshold)");
    // Noise of the surround: spread of the levels just around the peak.
    double n = 0, ss = 0;
    for (int v = std::max(0, bg - 8); v <= std::min(255, bg + 8); ++v)
      n += hist[v], ss += hist[v] * double(v - bg) * (v - bg);
    const double sigma = n > 0 ? std::sqrt(ss / n) : 0;
    threshold = bg + std::max(1, static_cast<int>(std::ceil(3 * sigma)));
  }
  if (background) *background = bg;
  if (threshold_used) *threshold_used = threshold;

  cv::Mat mask = max_image >= threshold;
  cv::Mat labels, stats, centroids;
  const int n = cv::connectedComponentsWithStats(mask, labels, stats, centroids, 8, CV_32S);
  int best = 0;
  for (int l = 1; l < n; ++l)
    if (best == 0 || stats.at<int>(l, cv::CC_STAT_AREA) > stats.at<int>(best, cv::CC_STAT_AREA))
      best = l;
  if (best == 0) throw std::runtime_error("fan-detect: the image is empty (all background)");
  mask = labels == best;
  // Fill holes (dark tissue inside the fan): background not connected to the image border.
  cv::Mat padded;
  cv::copyMakeBorder(mask, padded, 1, 1, 1, 1, cv::BORDER_CONSTANT, 0);
  cv::floodFill(padded, cv::Point(0, 0), 128);
  mask = padded(cv::Rect(1, 1, mask.cols, mask.rows)) != 128;
  return mask;
}

FanDetection detect_fan_detailed(const cv::Mat& max_image, int threshold) {
  int bg = 0, thr = 0;
  const cv::Mat mask = fan_content_mask(max_image, threshold, &bg, &thr);

  // Edge points: midpoints between a content pixel and a background neighbour in the image.
  std::vector<Pt> edges;
  for (int y = 0; y < mask.rows; ++y) {
    const std::uint8_t* row = mask.ptr<std::uint8_t>(y);
    const std::uint8_t* below = y + 1 < mask.rows ? mask.ptr<std::uint8_t>(y + 1) : nullptr;
    for (int x = 0; x < mask.cols; ++x) {
      if (x + 1 < mask.cols && (row[x] != 0) != (row[x + 1] != 0))
        edges.push_back({x + 0.5, double(y)});
      if (below && (row[x] != 0) != (below[x] != 0)) edges.push_back({double(x), y + 0.5});
    }
  }
  Context ctx{mask, edges, {}, 0, 0, cv::boundingRect(mask)};
  const cv::Moments mo = cv::moments(mask, true);
  ctx.cx = mo.m10 / mo.m00;
  ctx.cy = mo.m01 / mo.m00;
  const int step = mask.total() > 400000 ? 2 : 1;
  for (int y = 0; y < mask.rows; y += step)
    for (int x = 0; x < mask.cols; x += step)
      if (mask.at<std::uint8_t>(y, x)) ctx.content.push_back({double(x), double(y)});

  // Straight edges, longest first. Deterministic seed: the same input gives the same answer.
  std::mt19937 rng(20240601);
  std::vector<char> used(edges.size(), 0);
  std::vector<Segment> lines;
  const int min_points = std::max(20, std::min(mask.cols, mask.rows) / 20);
  while (static_cast<int>(lines.size()) < kMaxLines) {
    auto s = find_line(edges, used, rng, min_points);
    if (!s) break;
    for (std::size_t i = 0; i < edges.size(); ++i) {
      const double t = s->line.along(edges[i]);
      if (std::fabs(s->line.dist(edges[i])) <= 1.5 * kInlierTolPx && t >= s->t0 - 2 &&
          t <= s->t1 + 2)
        used[i] = 1;
    }
    lines.push_back(std::move(*s));
  }
  if (lines.size() < 2)
    throw std::runtime_error("fan-detect: found " + std::to_string(lines.size()) +
                             " straight edge(s) of the content, need two sides (is the fan cut "
                             "by the image border on both sides?)");

  Candidate best;
  for (std::size_t i = 0; i < lines.size(); ++i) {
    for (std::size_t j = i + 1; j < lines.size(); ++j) {
      for (Candidate c :
           {complete_convex(ctx, lines[i], lines[j]), complete_linear(ctx, lines[i], lines[j])}) {
        if (!c.ok) continue;
        score(mask, 2, &c.d);
        if (!best.ok || c.d.iou > best.d.iou) best = c;
      }
    }
  }
  if (!best.ok)
    throw std::runtime_error(
        "fan-detect: no pair of straight edges forms a fan (" + std::to_string(lines.size()) +
        " straight edges found). The outline of the content must show the fan's two sides: "
        "frames of tissue show it, a phantom in water (black apart from the echoes) does not");
  FanDetection d = best.d;
  score(mask, 1, &d);
  // A fan explains the content's outline; anything less is some other shape (a disc, a
  // rectangle cut by the image border, scanner UI) and a geometry from it would mislead.
  if (d.iou < kMinIou)
    throw std::runtime_error("fan-detect: the best fan matches the content only " +
                             fmt("%.1f", 100 * d.iou) + "% (IoU; need " +
                             fmt("%.0f", 100 * kMinIou) +
                             "%): the content is not fan-shaped. Best try:\n" + fan_report(d));
  d.background_level = bg;
  d.threshold = thr;
  d.content_px = static_cast<std::size_t>(cv::countNonZero(mask));
  return d;
}

FanGeometry detect_fan(const std::vector<cv::Mat>& frames, std::string* report) {
  FanDetection d = detect_fan_detailed(fan_max_image(frames));
  d.frames = static_cast<int>(frames.size());
  if (report) *report = fan_report(d);
  return d.fan;
}

std::string fan_report(const FanDetection& d) {
  const FanGeometry& f = d.fan;
  const bool convex = f.kind == FanGeometry::Kind::kConvex;
  std::ostringstream s;
  s << (convex ? "convex" : "linear") << " fan from " << d.frames << " frame(s) of "
    << f.image_width << "x" << f.image_height << "; content >= grey " << d.threshold
    << " (background " << d.background_level << "), " << d.content_px << " px\n";
  auto side = [&](const char* name, const FanEdgeFit& e) {
    s << name << e.points << " edge points over " << fmt("%.1f", e.length_px) << " px, rms "
      << fmt("%.2f", e.rms_px) << " px\n";
  };
  side("left side:  ", d.left);
  side("right side: ", d.right);
  if (convex) {
    s << "apex (" << fmt("%.2f", f.origin_x_px) << ", " << fmt("%.2f", f.origin_y_px)
      << ") px, angles " << fmt("%.3f", f.angle_min_rad / kDeg) << " .. "
      << fmt("%.3f", f.angle_max_rad / kDeg) << " deg (centre line "
      << fmt("%+.3f", 0.5 * (f.angle_min_rad + f.angle_max_rad) / kDeg) << " deg)\n";
    auto arc = [&](const char* name, int n, double rms, double r) {
      s << name << fmt("%.2f", r) << " px: ";
      if (n)
        s << n << " edge points, rms " << fmt("%.2f", rms) << " px\n";
      else
        s << "arc not in view, from the content extent\n";
    };
    arc("radius start ", d.inner_arc_points, d.inner_arc_rms_px, f.radius_start_px);
    arc("radius stop  ", d.outer_arc_points, d.outer_arc_rms_px, f.radius_stop_px);
  } else {
    s << "columns " << fmt("%.2f", f.linear_x_start_px) << " .. " << fmt("%.2f", f.linear_x_stop_px)
      << " px, rows " << fmt("%.2f", f.origin_y_px + f.radius_start_px) << " .. "
      << fmt("%.2f", f.origin_y_px + f.radius_stop_px) << " px\n";
  }
  s << "fan mask vs content: covers " << fmt("%.2f", 100 * d.coverage) << "% of the content, "
    << fmt("%.2f", 100 * d.precision) << "% of the mask is content (IoU "
    << fmt("%.2f", 100 * d.iou) << "%)";
  return s.str();
}

std::string fan_toml(const FanGeometry& f) {
  const bool convex = f.kind == FanGeometry::Kind::kConvex;
  std::ostringstream s;
  s << "[fan]\n"
    << "kind = \"" << (convex ? "convex" : "linear") << "\"\n"
    << "image_size_px = [" << f.image_width << ", " << f.image_height << "]\n"
    << "origin_px = [" << fmt("%.2f", f.origin_x_px) << ", " << fmt("%.2f", f.origin_y_px) << "]"
    << (convex ? "" : "  # linear: only y (the transducer row) is used") << "\n"
    << "radius_start_px = " << fmt("%.2f", f.radius_start_px) << "\n"
    << "radius_stop_px = " << fmt("%.2f", f.radius_stop_px) << "\n"
    << "angles_deg = [" << fmt("%.3f", f.angle_min_rad / kDeg) << ", "
    << fmt("%.3f", f.angle_max_rad / kDeg) << "]" << (convex ? "" : "  # unused (linear)") << "\n"
    << "linear_x_px = [" << fmt("%.2f", f.linear_x_start_px) << ", "
    << fmt("%.2f", f.linear_x_stop_px) << "]" << (convex ? "  # unused (convex)" : "") << "\n"
    << "clip_origin_px = [" << f.clip_x << ", " << f.clip_y << "]\n"
    << "clip_size_px = [" << f.clip_w << ", " << f.clip_h << "]\n";
  return s.str();
}

std::string fan_json(const FanDetection& d, const std::string& source) {
  const FanGeometry& f = d.fan;
  std::string esc;
  for (char c : source) {
    if (c == '"' || c == '\\') esc += '\\';
    if (static_cast<unsigned char>(c) < 0x20) continue;
    esc += c;
  }
  auto side = [](const FanEdgeFit& e) {
    return "{\"points\": " + std::to_string(e.points) +
           ", \"length_px\": " + fmt("%.2f", e.length_px) +
           ", \"rms_px\": " + fmt("%.3f", e.rms_px) + "}";
  };
  std::ostringstream s;
  s << "{\n  \"source\": \"" << esc << "\",\n  \"fan\": {\n"
    << "    \"kind\": \"" << (f.kind == FanGeometry::Kind::kConvex ? "convex" : "linear") << "\",\n"
    << "    \"image_size_px\": [" << f.image_width << ", " << f.image_height << "],\n"
    << "    \"origin_px\": [" << fmt("%.2f", f.origin_x_px) << ", " << fmt("%.2f", f.origin_y_px)
    << "],\n"
    << "    \"radius_start_px\": " << fmt("%.2f", f.radius_start_px) << ",\n"
    << "    \"radius_stop_px\": " << fmt("%.2f", f.radius_stop_px) << ",\n"
    << "    \"angles_deg\": [" << fmt("%.3f", f.angle_min_rad / kDeg) << ", "
    << fmt("%.3f", f.angle_max_rad / kDeg) << "],\n"
    << "    \"linear_x_px\": [" << fmt("%.2f", f.linear_x_start_px) << ", "
    << fmt("%.2f", f.linear_x_stop_px) << "],\n"
    << "    \"clip_origin_px\": [" << f.clip_x << ", " << f.clip_y << "],\n"
    << "    \"clip_size_px\": [" << f.clip_w << ", " << f.clip_h << "]\n  },\n"
    << "  \"quality\": {\n    \"frames\": " << d.frames << ",\n    \"threshold\": " << d.threshold
    << ",\n    \"background_level\": " << d.background_level
    << ",\n    \"content_px\": " << d.content_px
    << ",\n    \"coverage\": " << fmt("%.5f", d.coverage)
    << ",\n    \"precision\": " << fmt("%.5f", d.precision)
    << ",\n    \"iou\": " << fmt("%.5f", d.iou) << ",\n    \"left_side\": " << side(d.left)
    << ",\n    \"right_side\": " << side(d.right)
    << ",\n    \"inner_arc_points\": " << d.inner_arc_points
    << ",\n    \"outer_arc_points\": " << d.outer_arc_points << "\n  }\n}\n";
  return s.str();
}

namespace {

constexpr const char* kUsage =
    "usage: echosightd fan-detect FILE... [--json] [--threshold N] [--overlay PNG]\n"
    "\n"
    "Estimates the fan geometry (where the scanner draws its image) from recorded frames and\n"
    "prints it as the [fan] section of the echosightd configuration.\n"
    "\n"
    "  FILE            a PLUS sequence metafile (.mha / .igs.mha: all its frames are used) or\n"
    "                  grey / colour images (PNG, JPEG, ...); give several for a better fan\n"
    "  --json          print JSON (geometry and fit quality) instead of TOML\n"
    "  --threshold N   grey level at which content starts (default: from the background)\n"
    "  --overlay PNG   also write the max image with the detected fan outlined\n"
    "  -h, --help      this text\n"
    "\n"
    "The fit summary (edge points, residuals, mask agreement) is printed as # comments.\n"
    "Exit status: 0 found, 1 failed (unreadable file, no fan), 2 usage error.\n";

bool ends_with_ci(const std::string& s, const char* suffix) {
  const std::size_t n = std::strlen(suffix);
  if (s.size() < n) return false;
  for (std::size_t i = 0; i < n; ++i)
    if (std::tolower(static_cast<unsigned char>(s[s.size() - n + i])) != suffix[i]) return false;
  return true;
}

// Folds the frames of `path` into *max; returns how many it used.
int accumulate(const std::string& path, cv::Mat* max) {
  auto fold = [&](const cv::Mat& grey) {
    if (max->empty()) {
      *max = grey.clone();
    } else if (grey.size() != max->size()) {
      throw std::runtime_error(path + ": frames are " + std::to_string(grey.cols) + "x" +
                               std::to_string(grey.rows) + ", earlier input was " +
                               std::to_string(max->cols) + "x" + std::to_string(max->rows));
    } else {
      cv::max(*max, grey, *max);
    }
  };
  if (ends_with_ci(path, ".mha")) {
    MhaSequence seq(path);
    cv::Mat frame(seq.height(), seq.width(), CV_8UC1);
    int used = 0;
    for (std::size_t i = 0; seq.read_next_frame(frame.data); ++i) {
      if (!seq.image_ok(i)) continue;  // the scanner said this frame is not an image
      fold(frame);
      ++used;
    }
    if (seq.failed()) {
      if (used == 0) throw std::runtime_error(seq.error());
      std::fprintf(stderr, "fan-detect: warning: %s; using the %d frames before it\n", seq.error(),
                   used);
    }
    if (used == 0) throw std::runtime_error(path + ": no usable frames");
    return used;
  }
  const cv::Mat img = imageio::imread(path, cv::IMREAD_GRAYSCALE);
  if (img.empty()) throw std::runtime_error(path + ": cannot read as an image (or .mha)");
  fold(img);
  return 1;
}

void write_overlay(const std::string& path, const cv::Mat& max, const FanGeometry& f) {
  cv::Mat bgr;
  cv::cvtColor(max, bgr, cv::COLOR_GRAY2BGR);
  cv::Mat inside(max.size(), CV_8UC1);
  for (int y = 0; y < max.rows; ++y)
    for (int x = 0; x < max.cols; ++x) inside.at<std::uint8_t>(y, x) = f.contains(x, y) ? 255 : 0;
  std::vector<std::vector<cv::Point>> contours;
  cv::findContours(inside, contours, cv::RETR_EXTERNAL, cv::CHAIN_APPROX_NONE);
  cv::drawContours(bgr, contours, -1, cv::Scalar(0, 255, 0), 1);
  if (f.kind == FanGeometry::Kind::kConvex)
    cv::circle(bgr,
               cv::Point(static_cast<int>(std::lround(f.origin_x_px)),
                         static_cast<int>(std::lround(f.origin_y_px))),
               3, cv::Scalar(0, 0, 255), -1);
  if (!imageio::imwrite(path, bgr)) throw std::runtime_error(path + ": cannot write the overlay");
}

}  // namespace

int fan_detect_command(int argc, char** argv) {
  std::vector<std::string> files;
  bool json = false;
  int threshold = 0;
  std::string overlay;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "-h" || a == "--help") {
      std::fputs(kUsage, stdout);
      return 0;
    } else if (a == "--json") {
      json = true;
    } else if (a == "--threshold" || a == "--overlay") {
      if (i + 1 >= argc) {
        std::fprintf(stderr, "fan-detect: %s needs a value\n%s", a.c_str(), kUsage);
        return 2;
      }
      const std::string v = argv[++i];
      if (a == "--overlay") {
        overlay = v;
      } else {
        char* end = nullptr;
        const long t = std::strtol(v.c_str(), &end, 10);
        if (end == v.c_str() || *end != '\0' || t < 1 || t > 255) {
          std::fprintf(stderr, "fan-detect: --threshold %s: need a grey level 1..255\n", v.c_str());
          return 2;
        }
        threshold = static_cast<int>(t);
      }
    } else if (a.size() > 1 && a[0] == '-') {
      std::fprintf(stderr, "fan-detect: unknown option %s\n%s", a.c_str(), kUsage);
      return 2;
    } else {
      files.push_back(a);
    }
  }
  if (files.empty()) {
    std::fprintf(stderr, "fan-detect: no input file\n%s", kUsage);
    return 2;
  }
  try {
    cv::Mat max;
    int frames = 0;
    for (const std::string& f : files) frames += accumulate(f, &max);
    FanDetection d = detect_fan_detailed(max, threshold);
    d.frames = frames;
    std::string source = files[0];
    if (files.size() > 1) source += " (+" + std::to_string(files.size() - 1) + " more)";
    if (json) {
      std::fputs(fan_json(d, source).c_str(), stdout);
    } else {
      std::string report = "fan-detect: " + source + "\n" + fan_report(d);
      std::string commented = "# ";
      for (char c : report) commented += c == '\n' ? std::string("\n# ") : std::string(1, c);
      std::printf("%s\n%s", commented.c_str(), fan_toml(d.fan).c_str());
    }
    if (!overlay.empty()) write_overlay(overlay, max, d.fan);
  } catch (const std::exception& e) {
    // Messages of detect_fan already start with "fan-detect: ".
    const bool prefixed = std::strncmp(e.what(), "fan-detect: ", 12) == 0;
    std::fprintf(stderr, "echosightd %s%s\n", prefixed ? "" : "fan-detect: ", e.what());
    return 1;
  }
  return 0;
}

}  // namespace echosight
