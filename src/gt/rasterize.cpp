#include "dlsd/gt/rasterize.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <string>
#include <vector>

#include "dlsd/error.hpp"

namespace dlsd::gt {
namespace {

constexpr double kPi = std::numbers::pi;

// Segment prepared for fast point queries.
struct Prep {
  double ax, ay, dx, dy, len2, inv_len2;  // inv_len2 = 0 for a degenerate (point) segment
  double ux, uy, len;                     // unit direction (1, 0 when degenerate), length
};

Prep prepare(const Segment& s) {
  Prep p{};
  p.ax = s.x1;
  p.ay = s.y1;
  p.dx = s.x2 - s.x1;
  p.dy = s.y2 - s.y1;
  const double l2 = p.dx * p.dx + p.dy * p.dy;
  p.len2 = l2;
  p.len = std::sqrt(l2);
  p.inv_len2 = l2 > 0 ? 1.0 / l2 : 0.0;
  p.ux = p.len > 0 ? p.dx / p.len : 1.0;
  p.uy = p.len > 0 ? p.dy / p.len : 0.0;
  return p;
}

// Squared distance from (x, y) to the segment; writes the clamped projection parameter.
inline double dist2(const Prep& s, double x, double y, double* t_out) {
  const double px = x - s.ax, py = y - s.ay;
  double t = (px * s.dx + py * s.dy) * s.inv_len2;
  t = std::clamp(t, 0.0, 1.0);
  if (t_out) *t_out = t;
  const double ex = px - t * s.dx, ey = py - t * s.dy;
  return ex * ex + ey * ey;
}

// Intersects [lo, hi] with {x : c * x + k in [a, b]}.
void clip_linear(double c, double k, double a, double b, double& lo, double& hi) {
  if (std::abs(c) < 1e-12) {
    if (k < a || k > b) hi = lo - 1;  // empty
    return;
  }
  double x0 = (a - k) / c, x1 = (b - k) / c;
  if (x0 > x1) std::swap(x0, x1);
  lo = std::max(lo, x0);
  hi = std::min(hi, x1);
}

// The x interval where row y meets the capsule of radius R around the segment (the capsule is
// convex, so the union of its two disks and its rectangle meets a line in one interval).
// Returns false when the row misses it.
bool capsule_row(const Prep& s, double y, double R, double& xlo, double& xhi) {
  constexpr double kInf = std::numeric_limits<double>::infinity();
  xlo = kInf;
  xhi = -kInf;
  const double bx = s.ax + s.dx, by = s.ay + s.dy;
  for (int e = 0; e < 2; ++e) {
    const double cx = e ? bx : s.ax, cy = e ? by : s.ay;
    const double h2 = R * R - (y - cy) * (y - cy);
    if (h2 >= 0) {
      const double h = std::sqrt(h2);
      xlo = std::min(xlo, cx - h);
      xhi = std::max(xhi, cx + h);
    }
  }
  if (s.len > 0) {
    // 0 <= (p - a).u <= len and |(p - a) x u| <= R, with p = (x, y).
    double lo = -kInf, hi = kInf;
    const double qy = y - s.ay;
    clip_linear(s.ux, qy * s.uy - s.ax * s.ux, 0.0, s.len, lo, hi);
    clip_linear(s.uy, -qy * s.ux - s.ax * s.uy, -R, R, lo, hi);
    if (lo <= hi) {
      xlo = std::min(xlo, lo);
      xhi = std::max(xhi, hi);
    }
  }
  return xlo <= xhi;
}

void check_inputs(const Segments& segs, int width, int height, const RasterOptions& opt) {
  if (width <= 0 || height <= 0)
    fail(ErrorKind::Usage, "gt::rasterize: image size must be positive, got " + std::to_string(width) + "x" +
                               std::to_string(height));
  if (std::isnan(opt.max_dist)) fail(ErrorKind::Usage, "gt::rasterize: max_dist is NaN");
  for (std::size_t i = 0; i < segs.size(); ++i) {
    const Segment& s = segs[i];
    if (!std::isfinite(s.x1) || !std::isfinite(s.y1) || !std::isfinite(s.x2) || !std::isfinite(s.y2))
      fail(ErrorKind::Input, "gt::rasterize: segment " + std::to_string(i) + " has a non-finite coordinate");
  }
}

}  // namespace

float angle_mod_pi(double a) {
  a = std::fmod(a, kPi);
  if (a < 0) a += kPi;
  float f = static_cast<float>(a);
  // float(pi) rounds up past pi, so values just below pi would print as pi: that is 0 mod pi.
  if (!(f < static_cast<float>(kPi)) || f < 0) f = 0.0f;
  return f;
}

void rasterize_rows(const Segments& segs, int width, int height, int y0, int y1, const RasterOptions& opt,
                    float* df, float* af, std::int32_t* index) {
  check_inputs(segs, width, height, opt);
  if (y0 < 0 || y1 > height || y0 > y1)
    fail(ErrorKind::Usage, "gt::rasterize_rows: bad row range [" + std::to_string(y0) + ", " +
                               std::to_string(y1) + ") for height " + std::to_string(height));
  const bool bounded = opt.max_dist > 0 && std::isfinite(opt.max_dist);
  // Unbounded: a radius no pixel-to-segment distance can reach.
  double R = opt.max_dist;
  if (!bounded) {
    double m = 0;
    for (const Segment& s : segs)
      m = std::max({m, std::abs(s.x1), std::abs(s.x2), std::abs(s.y1), std::abs(s.y2)});
    R = std::hypot(double(width), double(height)) + 1.5 * m + 1;
  }
  const std::size_t n = std::size_t(y1 - y0) * width;
  std::vector<double> best(n, R * R);
  std::vector<std::int32_t> idx(n, -1);
  std::vector<Prep> prep(segs.size());
  for (std::size_t i = 0; i < segs.size(); ++i) prep[i] = prepare(segs[i]);

  for (std::size_t i = 0; i < prep.size(); ++i) {
    const Prep& s = prep[i];
    const double ylo = std::min(s.ay, s.ay + s.dy) - R, yhi = std::max(s.ay, s.ay + s.dy) + R;
    const int ya = std::max(y0, int(std::ceil(ylo - 1e-9)));
    const int yb = std::min(y1 - 1, int(std::floor(yhi + 1e-9)));
    for (int y = ya; y <= yb; ++y) {
      double xlo, xhi;
      if (!capsule_row(s, y, R, xlo, xhi)) continue;
      const int xa = std::max(0, int(std::ceil(std::max(xlo, -1.0) - 1e-9)));
      const int xb = std::min(width - 1, int(std::floor(std::min(xhi, double(width)) + 1e-9)));
      double* brow = best.data() + std::size_t(y - y0) * width;
      std::int32_t* irow = idx.data() + std::size_t(y - y0) * width;
      // Same distance as dist2(), split by the side of the projection (no clamp per pixel).
      const double qy = y - s.ay, tq = qy * s.dy, cq = qy * s.dx, ey = qy - s.dy;
      for (int x = xa; x <= xb; ++x) {
        const double px = x - s.ax, tn = px * s.dx + tq;
        double d2;
        if (tn <= 0 || s.inv_len2 == 0) {
          d2 = px * px + qy * qy;
        } else if (tn >= s.len2) {
          const double ex = px - s.dx;
          d2 = ex * ex + ey * ey;
        } else {
          const double cr = px * s.dy - cq;
          d2 = cr * cr * s.inv_len2;
        }
        if (d2 < brow[x]) {  // strict: the first segment wins ties (reference)
          brow[x] = d2;
          irow[x] = std::int32_t(i);
        }
      }
    }
  }

  std::vector<float> seg_angle(segs.size());
  for (std::size_t i = 0; i < segs.size(); ++i) seg_angle[i] = angle_mod_pi(segs[i].angle());
  const float far = float(bounded ? R : std::numeric_limits<double>::infinity());
  for (int y = y0; y < y1; ++y) {
    for (int x = 0; x < width; ++x) {
      const std::size_t k = std::size_t(y - y0) * width + x;
      const std::int32_t i = idx[k];
      if (index) index[k] = i;
      if (i < 0) {
        df[k] = far;
        af[k] = 0.0f;
        continue;
      }
      df[k] = float(std::sqrt(best[k]));
      af[k] = seg_angle[i];
      if (opt.angle == AngleMode::OffsetNormal && best[k] > 1e-12) {
        const Prep& s = prep[i];
        double t;
        dist2(s, x, y, &t);
        // Beside the segment the offset is perpendicular to it: the angles agree, skip atan2.
        if (t > 0 && t < 1) continue;
        const double ox = s.ax + t * s.dx - x, oy = s.ay + t * s.dy - y;
        af[k] = angle_mod_pi(std::atan2(oy, ox) + kPi / 2);
      }
    }
  }
}

Raster rasterize(const Segments& segs, int width, int height, const RasterOptions& opt) {
  check_inputs(segs, width, height, opt);
  Raster r{Image<float>(width, height), Image<float>(width, height), Image<std::int32_t>(width, height)};
  rasterize_rows(segs, width, height, 0, height, opt, r.df.data(), r.af.data(), r.index.data());
  return r;
}

}  // namespace dlsd::gt
