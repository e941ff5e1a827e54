// Sub-pixel line fit to a distance field (df_fit.hpp explains the why and the cost).
#include "dlsd/refine/df_fit.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <string>

#include "dlsd/error.hpp"

namespace dlsd::refine {
namespace {

struct Line {
  double cx, cy, d, theta;  // centre, normal offset, direction angle
};

// x-interval of { x : |a x + k| <= h } (k holds the y part); false when empty.
bool slab(double a, double k, double h, double& lo, double& hi) {
  if (std::abs(a) < 1e-12) {
    if (std::abs(k) > h) return false;
    lo = -1e300, hi = 1e300;
    return true;
  }
  const double x0 = (-h - k) / a, x1 = (h - k) / a;
  lo = std::min(x0, x1), hi = std::max(x0, x1);
  return true;
}

// Support of a line before a step: pixels on each side and their mean |residual|.
struct Support {
  int neg = 0, pos = 0;
  double mean_abs = 0;
};

// One IRLS Gauss-Newton step: returns false when there is too little support.
// e_i = sigma_i s_i - DF_i, de/dd = -sigma_i, de/dtheta = -sigma_i t_i (ds/dtheta = -t).
bool step(ImageView<const float> df, Line& L, double half_len, const DfFitOptions& o, Support& sup) {
  sup = {};
  const double ux = std::cos(L.theta), uy = std::sin(L.theta), nx = -uy, ny = ux;
  const double T = half_len - o.end_margin;
  const double y_ext = std::abs(uy) * T + std::abs(ny) * (o.band + std::abs(L.d));
  const int y0 = std::max(0, int(std::ceil(L.cy - y_ext))),
            y1 = std::min(df.height - 1, int(std::floor(L.cy + y_ext)));
  double a11 = 0, a12 = 0, a22 = 0, b1 = 0, b2 = 0;
  int n = 0;
  for (int y = y0; y <= y1; ++y) {
    const double dy = y - L.cy;
    double lo_s, hi_s, lo_t, hi_t;
    if (!slab(nx, ny * dy - nx * L.cx - L.d, o.band, lo_s, hi_s)) continue;
    if (!slab(ux, uy * dy - ux * L.cx, T, lo_t, hi_t)) continue;
    const int xa = std::max({0, int(std::ceil(std::max(lo_s, lo_t)))});
    const int xb = std::min({df.width - 1, int(std::floor(std::min(hi_s, hi_t)))});
    // A pixel that does not take part (DF at or above df_max, or NaN) adds w = 0 and e = 0
    // instead of a `continue`, which leaves every sum exactly as skipping it would (x + 0 and
    // x + (-0) are x), and the side counts are added, not chosen by a branch on the sign of s.
    const float* row = df.row(y);
    for (int x = xa; x <= xb; ++x) {
      const double D = row[x];
      const bool in = D < o.df_max;  // false for NaN
      const double dx = x - L.cx, s = nx * dx + ny * dy - L.d, t = ux * dx + uy * dy;
      const bool neg = s < 0;
      const double sg = neg ? -1.0 : 1.0, e = in ? sg * s - D : 0.0, ae = std::abs(e);
      const double w = !in ? 0.0 : ae <= o.huber ? 1.0 : o.huber / ae;
      // Rows of J = -(sigma, sigma t); normal equations J^T W J delta = -J^T W e.
      a11 += w, a12 += w * t, a22 += w * t * t;
      b1 += w * sg * e, b2 += w * sg * t * e;
      n += in;
      sup.neg += in && neg;
      sup.pos += in && !neg;
      sup.mean_abs += ae;
    }
  }
  sup.mean_abs /= std::max(n, 1);
  const double det = a11 * a22 - a12 * a12;
  if (n < o.min_pixels || !(det > 1e-9 * a11 * a22) || a11 <= 0) return false;
  L.d += (a22 * b1 - a12 * b2) / det;
  L.theta += (a11 * b2 - a12 * b1) / det;
  return std::isfinite(L.d) && std::isfinite(L.theta);
}

// The original endpoints projected onto the fitted line (same extent, same order).
Segment project(const Segment& s, const Line& L) {
  const double ux = std::cos(L.theta), uy = std::sin(L.theta);
  const double px = L.cx - uy * L.d, py = L.cy + ux * L.d;  // a point of the line
  auto onto = [&](double x, double y, double& ox, double& oy) {
    const double t = (x - px) * ux + (y - py) * uy;
    ox = px + t * ux, oy = py + t * uy;
  };
  Segment r;
  onto(s.x1, s.y1, r.x1, r.y1);
  onto(s.x2, s.y2, r.x2, r.y2);
  return r;
}

}  // namespace

void DfFitOptions::validate() const {
  auto bad = [](double v, double lo, double hi) { return !(v >= lo && v <= hi); };
  auto need = [](bool ok, const std::string& what) {
    if (!ok) fail(ErrorKind::Usage, "DfFitOptions." + what);
  };
  need(!bad(band, 0.5, 10), "band out of [0.5, 10]: " + std::to_string(band));
  need(!bad(df_max, 0.1, 100), "df_max out of [0.1, 100]: " + std::to_string(df_max));
  need(!bad(end_margin, 0, 100), "end_margin out of [0, 100]: " + std::to_string(end_margin));
  need(!bad(huber, 1e-3, 100), "huber out of [0.001, 100]: " + std::to_string(huber));
  need(iterations >= 1 && iterations <= 100, "iterations out of [1, 100]: " + std::to_string(iterations));
  need(min_pixels >= 2, "min_pixels below 2: " + std::to_string(min_pixels));
  need(!bad(max_shift, 0, 100), "max_shift out of [0, 100]: " + std::to_string(max_shift));
  need(!bad(max_turn_deg, 0, 90), "max_turn_deg out of [0, 90]: " + std::to_string(max_turn_deg));
  need(!bad(min_side_fraction, 0, 0.5),
       "min_side_fraction out of [0, 0.5]: " + std::to_string(min_side_fraction));
  need(!bad(max_mean_residual, 0, 100),
       "max_mean_residual out of [0, 100]: " + std::to_string(max_mean_residual));
}

DfFitResult fit_to_distance_field(ImageView<const float> df, const Segments& segs, const DfFitOptions& opt) {
  opt.validate();
  if (df.empty()) fail(ErrorKind::Usage, "fit_to_distance_field: empty DF");
  DfFitResult out;
  out.lines = segs;
  out.fit.assign(segs.size(), 0);
  const double max_turn = opt.max_turn_deg * std::numbers::pi / 180.0;
  for (std::size_t i = 0; i < segs.size(); ++i) {
    const Segment& s = segs[i];
    if (!std::isfinite(s.x1) || !std::isfinite(s.y1) || !std::isfinite(s.x2) || !std::isfinite(s.y2))
      fail(ErrorKind::Input, "fit_to_distance_field: segment " + std::to_string(i) + " is not finite");
    const double len = s.length();
    // Far outside any field (also keeps the int conversions in step() defined): kept.
    const double far = 1e6 + df.width + df.height;
    if (len <= 2 * opt.end_margin + 1 ||
        std::max({std::abs(s.x1), std::abs(s.y1), std::abs(s.x2), std::abs(s.y2)}) > far)
      continue;
    const Point2 c = s.mid();
    const Line start{c.x, c.y, 0.0, s.angle()};
    Line L = start;
    bool ok = true;
    Support sup;
    for (int it = 0; it < opt.iterations && ok; ++it) ok = step(df, L, 0.5 * len, opt, sup);
    // Judge the final line (one more evaluation, its update dropped): pixels from one side only
    // admit a wrong "mirror" solution (a start 2 px off converges half way), and a large mean
    // residual means the DF does not show one straight line here.
    Line last = L;
    ok = ok && step(df, last, 0.5 * len, opt, sup);
    const int n = sup.neg + sup.pos;
    ok = ok && std::min(sup.neg, sup.pos) >= std::max(2, int(opt.min_side_fraction * n)) &&
         sup.mean_abs <= opt.max_mean_residual;
    // Shift of the new line at the segment's centre, and the turn (mod pi).
    const double turn = std::abs(std::remainder(L.theta - start.theta, std::numbers::pi));
    const double shift = std::abs(L.d) / std::max(std::cos(turn), 1e-9);
    if (!ok || shift > opt.max_shift || turn > max_turn) continue;
    out.lines[i] = project(s, L);
    out.fit[i] = 1;
  }
  return out;
}

}  // namespace dlsd::refine
