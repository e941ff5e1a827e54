// Validation (IPOL 2012, sections 3.6 "NFA computation" and 3.7 "Rectangle improvement").
// NFA = N_tests * B(n, k, p): n pixels in the rectangle, k of them aligned at precision p,
// N_tests = (XY)^(5/2) * 11. B is the binomial tail, summed from k until the remaining terms
// are bounded by 10% of the running result (the truncation of the published program).
#include <algorithm>
#include <cmath>
#include <limits>

#include "dlsd/error.hpp"
#include "internal.hpp"

namespace dlsd::lsd::detail::DLSD_LSD_ARCH {
namespace {

// log Gamma(x): Lanczos' series for x <= 15, Windschitl's formula above (as in IPOL 2012).
double log_gamma_lanczos(double x) {
  static constexpr double q[7] = {75122.6331530, 80916.6278952, 36308.2951477, 8687.24529705,
                                  1168.92649479, 83.8676043424, 2.50662827511};
  double a = (x + 0.5) * std::log(x + 5.5) - (x + 5.5);
  double b = 0.0;
  double xn = 1.0;
  for (int n = 0; n < 7; ++n) {
    a -= std::log(x + double(n));
    b += q[n] * xn;
    xn *= x;
  }
  return a + std::log(b);
}

double log_gamma_windschitl(double x) {
  return 0.918938533204673 + (x - 0.5) * std::log(x) - x +
         0.5 * x * std::log(x * std::sinh(1.0 / x) + 1.0 / (810.0 * std::pow(x, 6.0)));
}

double log_gamma(double x) {
  return x > 15.0 ? log_gamma_windschitl(x) : log_gamma_lanczos(x);
}

bool near_zero(double a) {
  return std::fabs(a) <=
             100.0 * std::numeric_limits<double>::epsilon() * std::numeric_limits<double>::min() ||
         a == 0.0;
}

// Linear interpolation of the y of segment (x1,y1)-(x2,y2) at x; for a vertical segment the
// lower (lo) or higher (!lo) end.
double inter_y(double x, double x1, double y1, double x2, double y2, bool lo) {
  const double d = std::fabs(x1 - x2);
  const double m = std::max(std::fabs(x1), std::fabs(x2));
  const bool vertical = x1 == x2 || d / std::max(m, std::numeric_limits<double>::min()) <=
                                        100.0 * std::numeric_limits<double>::epsilon();
  if (vertical) {
    if (y1 < y2) return lo ? y1 : y2;
    if (y1 > y2) return lo ? y2 : y1;
  }
  return y1 + (x - x1) * (y2 - y1) / (x2 - x1);
}

// Pixels (x, y) with integer coordinates inside the rectangle, column by column: for each
// integer x in [ceil(vx[0]), vx[2]] the y from ceil(lower side) to the upper side.
// Vertices are ordered so that 0 is the leftmost, 1 the one of largest y, 2 the rightmost and
// 3 the one of smallest y.
template <class Fn>
void for_rect_pixels(const Rect& r, Fn&& fn) {
  const double hw = r.width / 2.0;
  double vx[4], vy[4];
  const double cx[4] = {r.x1 - r.dy * hw, r.x2 - r.dy * hw, r.x2 + r.dy * hw, r.x1 + r.dy * hw};
  const double cy[4] = {r.y1 + r.dx * hw, r.y2 + r.dx * hw, r.y2 - r.dx * hw, r.y1 - r.dx * hw};
  int offset;
  if (r.x1 < r.x2 && r.y1 <= r.y2)
    offset = 0;
  else if (r.x1 >= r.x2 && r.y1 < r.y2)
    offset = 1;
  else if (r.x1 > r.x2 && r.y1 >= r.y2)
    offset = 2;
  else
    offset = 3;
  for (int n = 0; n < 4; ++n) {
    vx[n] = cx[(offset + n) % 4];
    vy[n] = cy[(offset + n) % 4];
  }
  for (int x = int(std::ceil(vx[0])); double(x) <= vx[2]; ++x) {
    const double xd = x;
    const double ys = xd < vx[3] ? inter_y(xd, vx[0], vy[0], vx[3], vy[3], true)
                                 : inter_y(xd, vx[3], vy[3], vx[2], vy[2], true);
    const double ye = xd < vx[1] ? inter_y(xd, vx[0], vy[0], vx[1], vy[1], false)
                                 : inter_y(xd, vx[1], vy[1], vx[2], vy[2], false);
    for (int y = int(std::ceil(ys)); double(y) <= ye; ++y) fn(x, y);
  }
}

}  // namespace

void fill_log_factorials(std::vector<double>& table, int size) {
  table.resize(std::size_t(size));
  for (int i = 0; i < size; ++i) table[std::size_t(i)] = log_gamma(double(i) + 1.0);
}

double nfa(int n, int k, double p, double logNT, const LogFactorials& lf) {
  if (n < 0 || k < 0 || k > n || p <= 0 || p >= 1) fail(ErrorKind::Internal, "lsd: nfa: bad arguments");
  if (n == 0 || k == 0) return -logNT;
  if (n == k) return -logNT - double(n) * std::log10(p);
  const auto log_fact = [&lf](int i) { return i < lf.size ? lf.v[i] : log_gamma(double(i) + 1.0); };
  const double p_term = p / (1.0 - p);
  const double log1term = log_fact(n) - log_fact(k) - log_fact(n - k) + double(k) * std::log(p) +
                          double(n - k) * std::log(1.0 - p);
  double term = std::exp(log1term);
  if (near_zero(term)) {
    // Underflow: the first term is then a good approximation of the tail.
    if (double(k) > double(n) * p) return -log1term / std::log(10.0) - logNT;
    return -logNT;
  }
  double bin_tail = term;
  constexpr double tolerance = 0.1;
  for (int i = k + 1; i <= n; ++i) {
    const double bin_term = double(n - i + 1) / double(i);
    const double mult_term = bin_term * p_term;
    term *= mult_term;
    bin_tail += term;
    if (bin_term < 1.0) {
      // The remaining terms are bounded by a geometric series of ratio mult_term.
      const double err = term * ((1.0 - std::pow(mult_term, double(n - i + 1))) / (1.0 - mult_term) - 1.0);
      if (err < tolerance * std::fabs(-std::log10(bin_tail) - logNT) * bin_tail) break;
    }
  }
  return -std::log10(bin_tail) - logNT;
}

// The rectangle on the NFA field's grid (Field::offset): the same rectangle moved by offset.
static Rect on_grid(const Rect& r, double offset) {
  Rect m = r;
  m.x1 += offset, m.y1 += offset, m.x2 += offset, m.y2 += offset, m.x += offset, m.y += offset;
  return m;
}

// Pixels of r inside the image and, for each of the M precisions, how many are aligned with
// r.theta: one enumeration serves several precision steps (same geometry, same tests).
template <int M>
void rect_counts_exact(const Rect& r, const Field& nf, const double* precs, int& pts, int* alg) {
  int n = 0, cnt[M] = {};
  const int w = nf.w, h = nf.h;
  for_rect_pixels(nf.offset != 0 ? on_grid(r, nf.offset) : r, [&](int x, int y) {
    if (x < 0 || y < 0 || x >= w || y >= h) return;
    ++n;
    const double a = nf.angle_at(std::size_t(y) * w + x);
    if (a == kNotDefD) return;
    const double d = aligned_dist(a, r.theta);
    for (int j = 0; j < M; ++j) cnt[j] += int(d <= precs[j]);
  });
  pts = n;
  for (int j = 0; j < M; ++j) alg[j] = cnt[j];
}

// The same counts, pre-tested on the angle codes (2-byte words, mostly cached; the angles
// themselves are mostly not even computed, internal.hpp Field). In code units (step = 2pi /
// 4096) a pixel's angle a is within 0.5 + 7e-4 of its code c (1e-6 rad: gradient.cpp's
// approximate atan2), so the circular distance of c to t = theta / step is within that of a's;
// aligned_dist(a, theta) equals the latter to 1e-11 rad when all precisions are below pi/2 (the
// published fold by 6.28318530718 once above 3pi/2; theta in (-pi, 2pi], a in [-pi, 2pi]). So a
// code farther than kMargin = 0.5 + 1e-3 from either side of a precision's arc decides that
// precision as the exact test would, and the codes within it go to the exact test.
// The arcs are integer code intervals, found once per rectangle: the codes within X of t
// (circularly) are lo, lo + 1, ..., lo + len - 1 (mod 4096) with lo = ceil(t - X), so a pixel's
// test is one subtraction and one unsigned comparison per arc. The arcs are computed in real
// arithmetic from the doubles t and X and widened by 1e-6 code units against their rounding,
// which only sends a few more codes to the exact test.
struct CodeArc {
  std::uint32_t lo = 0, len = 0;  // lo taken mod 4096
  bool has(std::uint32_t c) const { return ((c - lo) & std::uint32_t(kCodeMask)) < len; }
};
inline CodeArc arc_within(double t, double X) {
  if (X < 0) return {};
  const double lo = std::ceil(t - X), hi = std::floor(t + X);
  return {std::uint32_t(std::int64_t(lo) & kCodeMask), std::uint32_t(std::max(0.0, hi - lo + 1))};
}

template <int M>
void rect_counts(const Rect& r, const Field& nf, const double* precs, int& pts, int* alg) {
  constexpr double kMargin = 0.5 + 1e-3, kWiden = 1e-6;
  if (!nf.code || !(precs[0] < 1.5 && r.theta > -kPi && r.theta <= 2 * kPi)) {
    rect_counts_exact<M>(r, nf, precs, pts, alg);
    return;
  }
  const double t = r.theta * kCodeScale;
  CodeArc sure[M], maybe[M];  // sure: aligned for precision j; outside maybe: not aligned
  for (int j = 0; j < M; ++j) {
    const double pc = precs[j] * kCodeScale;
    sure[j] = arc_within(t, pc - kMargin - kWiden);
    maybe[j] = arc_within(t, pc + kMargin + kWiden);
  }
  int n = 0, cnt[M] = {};
  const int w = nf.w, h = nf.h;
  for_rect_pixels(nf.offset != 0 ? on_grid(r, nf.offset) : r, [&](int x, int y) {
    if (x < 0 || y < 0 || x >= w || y >= h) return;
    ++n;
    const std::size_t k = std::size_t(y) * w + x;
    const std::uint16_t word = nf.code[k];
    if (word & kNoAngle) return;
    const std::uint32_t c = word & kCodeMask;
    bool near = false;
    for (int j = 0; j < M; ++j) near |= maybe[j].has(c) && !sure[j].has(c);
    if (near) [[unlikely]] {
      const double d = aligned_dist(nf.angle_at(k), r.theta);
      for (int j = 0; j < M; ++j) cnt[j] += int(d <= precs[j]);
      return;
    }
    for (int j = 0; j < M; ++j) cnt[j] += int(sure[j].has(c));
  });
  pts = n;
  for (int j = 0; j < M; ++j) alg[j] = cnt[j];
}

double rect_nfa(const Rect& r, const Field& nf, double logNT, const LogFactorials& lf) {
  int pts = 0, alg = 0;
  rect_counts<1>(r, nf, &r.prec, pts, &alg);
  return nfa(pts, alg, r.p, logNT, lf);
}

double rect_improve(Rect& rec, const Field& nf, double logNT, double log_eps, const LogFactorials& lf) {
  constexpr double delta = 0.5, delta_2 = delta / 2.0;
  auto try_better = [&](Rect& r, double& log_nfa) {
    const double v = rect_nfa(r, nf, logNT, lf);
    if (v > log_nfa) {
      log_nfa = v;
      rec = r;
    }
  };
  // rec as is, then (if needed) 5 halvings of its precision, counted in one enumeration;
  // returns the best and leaves its rectangle in rec.
  auto with_finer_precisions = [&](bool include_self, double log_nfa) {
    double p[6], prec[6];
    p[0] = rec.p;
    prec[0] = rec.prec;
    for (int j = 1; j < 6; ++j) p[j] = p[j - 1] / 2.0, prec[j] = p[j] * kPi;
    int pts = 0, alg[6];
    if (include_self)
      rect_counts<6>(rec, nf, prec, pts, alg);
    else
      rect_counts<5>(rec, nf, prec + 1, pts, alg);
    const int* a = include_self ? alg + 1 : alg;
    if (include_self) {
      log_nfa = nfa(pts, alg[0], rec.p, logNT, lf);
      if (log_nfa > log_eps) return log_nfa;
    }
    const Rect base = rec;
    for (int j = 1; j < 6; ++j) {
      const double v = nfa(pts, a[j - 1], p[j], logNT, lf);
      if (v > log_nfa) {
        log_nfa = v;
        rec = base;
        rec.p = p[j];
        rec.prec = prec[j];
      }
    }
    return log_nfa;
  };
  // 0. the rectangle itself, 1. finer precisions
  double log_nfa = with_finer_precisions(true, 0.0);
  if (log_nfa > log_eps) return log_nfa;
  // 2. narrower rectangle
  {
    Rect r = rec;
    for (int n = 0; n < 5; ++n)
      if (r.width - delta >= 0.5) {
        r.width -= delta;
        try_better(r, log_nfa);
      }
  }
  if (log_nfa > log_eps) return log_nfa;
  // 3. and 4. move one side, then the other, inwards by delta/2 (width - delta)
  for (const double sgn : {1.0, -1.0}) {
    Rect r = rec;
    for (int n = 0; n < 5; ++n)
      if (r.width - delta >= 0.5) {
        r.x1 += -r.dy * delta_2 * sgn;
        r.y1 += r.dx * delta_2 * sgn;
        r.x2 += -r.dy * delta_2 * sgn;
        r.y2 += r.dx * delta_2 * sgn;
        r.width -= delta;
        try_better(r, log_nfa);
      }
    if (log_nfa > log_eps) return log_nfa;
  }
  // 5. even finer precisions
  return with_finer_precisions(false, log_nfa);
}

}  // namespace dlsd::lsd::detail::DLSD_LSD_ARCH
