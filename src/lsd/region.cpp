// Line-support regions (IPOL 2012, sections 3.4 "Region growing", 3.5 "Rectangular
// approximation" and 3.8 "Refinement of the candidates").
#include <algorithm>
#include <cmath>
#include <limits>

#include "dlsd/error.hpp"
#include "internal.hpp"

namespace dlsd::lsd::detail::DLSD_LSD_ARCH {
namespace {

double dist(double x1, double y1, double x2, double y2) {
  // sqrt of the sum of squares, as the published dist() (hypot rounds differently and is slower).
  return std::sqrt((x2 - x1) * (x2 - x1) + (y2 - y1) * (y2 - y1));
}

// Signed difference a - b wrapped to (-pi, pi].
double angle_diff_signed(double a, double b) {
  a -= b;
  while (a <= -kPi) a += k2Pi;
  while (a > kPi) a -= k2Pi;
  return a;
}

// Relative comparison used by the published program (100 ulp of the larger magnitude).
bool double_equal(double a, double b) {
  if (a == b) return true;
  const double diff = std::fabs(a - b);
  double m = std::max(std::fabs(a), std::fabs(b));
  if (m < std::numeric_limits<double>::min()) m = std::numeric_limits<double>::min();
  return diff / m <= 100.0 * std::numeric_limits<double>::epsilon();
}

// Principal axis of the magnitude-weighted inertia matrix: the eigenvector of the smallest
// eigenvalue, oriented like the region's mean level-line angle.
double region_theta(const Pt* reg, int n, double cx, double cy, const Field& f, double reg_angle,
                    double prec) {
  double ixx = 0, iyy = 0, ixy = 0;
  for (int i = 0; i < n; ++i) {
    const double wgt = f.mag_at(std::size_t(reg[i].y) * f.w + reg[i].x);
    const double ex = reg[i].x - cx, ey = reg[i].y - cy;
    ixx += ey * ey * wgt;
    iyy += ex * ex * wgt;
    ixy -= ex * ey * wgt;
  }
  if (double_equal(ixx, 0) && double_equal(iyy, 0) && double_equal(ixy, 0))
    fail(ErrorKind::Internal, "lsd: region2rect: null inertia matrix");
  const double lambda = 0.5 * (ixx + iyy - std::sqrt((ixx - iyy) * (ixx - iyy) + 4.0 * ixy * ixy));
  double theta =
      std::fabs(ixx) > std::fabs(iyy) ? std::atan2(lambda - ixx, ixy) : std::atan2(ixy, lambda - iyy);
  if (std::fabs(angle_diff_signed(theta, reg_angle)) > prec) theta += kPi;
  return theta;
}

double density(int reg_size, const Rect& r) {
  return double(reg_size) / (dist(r.x1, r.y1, r.x2, r.y2) * r.width);
}

// Second refinement: shrink the region around the seed (radius x 0.75 per step) until dense.
bool reduce_radius(RegionBuf& reg, int& reg_size, const Field& f, double reg_angle, double prec, double p,
                   Rect& rec, std::uint16_t* used, double density_th) {
  double dens = density(reg_size, rec);
  if (dens >= density_th) return true;
  const double xc = reg[0].x, yc = reg[0].y;
  double rad = std::max(dist(xc, yc, rec.x1, rec.y1), dist(xc, yc, rec.x2, rec.y2));
  while (dens < density_th) {
    rad *= 0.75;
    for (int i = 0; i < reg_size; ++i)
      if (dist(xc, yc, reg[i].x, reg[i].y) > rad) {
        set_unused(used[std::size_t(reg[i].y) * f.w + reg[i].x]);
        reg[i] = reg[std::size_t(reg_size - 1)];
        --reg_size;
        --i;
      }
    if (reg_size < 2) return false;
    region2rect(reg.data(), reg_size, f, reg_angle, prec, p, rec);
    dens = density(reg_size, rec);
  }
  return true;
}

}  // namespace

namespace {

// Region growing with the exact published test: the mean angle atan2(sum sin, sum cos) after
// every addition, compared with each candidate's angle (used when no unit vectors exist).
void grow_exact(const Field& f, RegionBuf& reg, int& reg_size, double& reg_angle, std::uint16_t* used,
                double prec) {
  const int w = f.w, h = f.h;
  reg_angle = f.angle(reg[0].x, reg[0].y);
  double sumdx = std::cos(reg_angle), sumdy = std::sin(reg_angle);
  for (int i = 0; i < reg_size; ++i) {
    const int px = reg[std::size_t(i)].x, py = reg[std::size_t(i)].y;
    for (int xx = px - 1; xx <= px + 1; ++xx) {
      if (xx < 0 || xx >= w) continue;
      for (int yy = py - 1; yy <= py + 1; ++yy) {
        if (yy < 0 || yy >= h) continue;
        const std::size_t k = std::size_t(yy) * w + xx;
        if (!is_free(used[k])) continue;
        const double a = f.angle_at(k);
        if (!aligned(a, reg_angle, prec)) continue;
        used[k] = std::uint16_t(used[k] | kUsed);
        reg[std::size_t(reg_size++)] = {xx, yy};
        sumdx += std::cos(a);
        sumdy += std::sin(a);
        reg_angle = std::atan2(sumdy, sumdx);
      }
    }
  }
}

// The trigonometry-free test on the sums S = (sum cos, sum sin) of the region's double unit
// vectors and the candidate's unit vector u: the angle between them is within prec (< pi/2)
// iff |cross(S,u)| - dot(S,u) tan(prec) < 0 (that expression is |S| sin(|phi| - prec) /
// cos(prec) for any angle phi between them). Only when it is within a relative 1e-9 of zero is
// the published test evaluated, with theta() = atan2 of the current sums (the seed's angle
// before the first addition), so the decisions are the published ones.
template <class Theta>
inline bool exact_ok(double sx, double sy, double ux, double uy, double tp, const Field& f, std::size_t k,
                     double prec, Theta&& theta) {
  const double dot = sx * ux + sy * uy, cr = sx * uy - sy * ux;
  const double tol = 1e-9 * (std::fabs(sx) + std::fabs(sy));
  const double lhs = std::fabs(cr) - dot * tp;
  if (dot > tol && std::fabs(lhs) > tol * (1.0 + tp)) return lhs < 0;
  if (dot < -tol) return false;
  return aligned(f.angle_at(k), theta(), prec);
}

// Unit vectors of the angle codes (internal.hpp), as floats: 32 KiB, they stay in L1.
struct CodeTable {
  float v[2 * kAngleCodes];
};
const CodeTable& code_table() {
  static const CodeTable t = [] {
    CodeTable c{};
    for (int q = 0; q < kAngleCodes; ++q) {
      const double a = double(q) * (2.0 * kPi / double(kAngleCodes));
      c.v[2 * q] = float(std::cos(a));
      c.v[2 * q + 1] = float(std::sin(a));
    }
    return c;
  }();
  return t;
}

// Bounds of the pre-test (grow_fast). step = 2pi / 4096. A code's table vector u' is within
// kDelta of the pixel's double unit vector u (|a - code*step| <= step/2 + 1e-6 with the
// approximate atan2 of gradient.cpp, float rounding < 9e-8) and its direction within kEu of
// u's.
constexpr double kStep = 2.0 * kPi / double(kAngleCodes);
constexpr double kDelta = kStep / 2.0 + 1.1e-6;
constexpr double kEu = kStep / 2.0 + 1.2e-6;

// The decisions of exact_ok with the exact sums, at a fraction of the memory traffic: the
// candidates are pre-tested with their angle code (read with their `used` state) and
// approximate sums S' of the region's table vectors, both in the L1/L2 caches. With n pixels
// in the region, |S' - S| <= err = n (kDelta + 4e-16 n) (table error and the rounding of both
// double sums), so the direction of S' is within asin(err / |S'|) <= 1.05 err / |S'| of S's
// when err <= |S'| / 2, and the angle phi' between S' and u' within e = 1.05 err / |S'| + kEu of
// the exact one. The pre-test's |cross| - dot tan(prec) equals |S'||u'| sin(|phi'| - prec) /
// cos(prec) up to 1e-15 L1(S') (1 + tan(prec)), so when its magnitude exceeds
//   margin = (1 + 1e-7) / cos(prec) (1.05 err + kEu L1(S')) + 1e-12 L1(S') (1 + tan(prec))
// (L1 >= |S'| >= L1 / sqrt 2; err <= 0.35 L1 ensures err <= |S'| / 2), |phi'| - prec and
// |phi| - prec have the same sign and are at least 1e-3 rad from zero, where exact_ok decides
// by that sign too. Otherwise exact_ok runs on the exact sums, which are accumulated (in the
// region's order, as the published program adds them) only then and at the end.
void grow_fast(const Field& f, RegionBuf& reg, int& reg_size, double& reg_angle, std::uint16_t* used,
               const Tolerance& tol, int angle_min_size) {
  const int w = f.w, h = f.h;
  const float* tab = code_table().v;
  const double prec = tol.prec, tp = tol.tp, cp = tol.cp;
  const double k1 = 1.05 * (1.0 + 1e-7) / cp, k2 = kEu * (1.0 + 1e-7) / cp + 1e-12 * (1.0 + tp);
  const std::size_t k0 = std::size_t(reg[0].y) * w + reg[0].x;
  const float* t0 = tab + 2 * (used[k0] & kCodeMask);
  double ax = t0[0], ay = t0[1];  // approximate sums S'
  // Exact sums of reg[0 .. ex_n), caught up on demand.
  int ex_n = 0;
  double ex_x = 0, ex_y = 0;
  auto exact_sums = [&] {
    for (; ex_n < reg_size; ++ex_n) {
      const std::size_t k = std::size_t(reg[std::size_t(ex_n)].y) * w + reg[std::size_t(ex_n)].x;
      // For region2rect, which follows for the regions kept.
      if (f.fmag)
        __builtin_prefetch(f.fmag + k);
      else
        __builtin_prefetch(f.mag + k);
      double u0, u1;
      f.unit_at(k, u0, u1);
      if (ex_n == 0)
        ex_x = u0, ex_y = u1;
      else
        ex_x += u0, ex_y += u1;
    }
  };
  auto theta = [&] { return reg_size == 1 ? f.angle_at(k0) : std::atan2(ex_y, ex_x); };
  // One candidate (xx, yy) at index k, with `used` word c (free).
  auto visit = [&](int xx, int yy, std::size_t k, std::uint16_t c) {
    const float* t = tab + 2 * (c & kCodeMask);
    const double ux = t[0], uy = t[1];
    const double dot = ax * ux + ay * uy, cr = ax * uy - ay * ux;
    const double lhs = std::fabs(cr) - dot * tp;
    const double l1 = std::fabs(ax) + std::fabs(ay);
    const double n = reg_size;
    const double err = n * (kDelta + 4e-16 * n);
    const double margin = err <= 0.35 * l1 ? k1 * err + k2 * l1 : std::numeric_limits<double>::infinity();
    bool ok = lhs < 0;
    if (!(std::fabs(lhs) > margin)) [[unlikely]] {
      exact_sums();
      double u0, u1;
      f.unit_at(k, u0, u1);
      ok = exact_ok(ex_x, ex_y, u0, u1, tp, f, k, prec, theta);
    }
    // Branch-free addition: the outcome is close to a coin flip for the candidates.
    const double m = ok ? 1.0 : 0.0;
    used[k] = std::uint16_t(c | (ok ? kUsed : 0));
    reg[std::size_t(reg_size)] = {xx, yy};
    reg_size += int(ok);
    ax += m * ux;
    ay += m * uy;
  };
  const std::ptrdiff_t sw = w;
  for (int i = 0; i < reg_size; ++i) {
    const int px = reg[std::size_t(i)].x, py = reg[std::size_t(i)].y;
    const std::size_t kc = std::size_t(py) * w + px;
    if (px >= 1 && px + 1 < w && py >= 1 && py + 1 < h) {
      // Interior: the 8 neighbours without bounds checks, in the published order.
      for (int dx = -1; dx <= 1; ++dx)
        for (int dy = -1; dy <= 1; ++dy) {
          const std::size_t k = std::size_t(std::ptrdiff_t(kc) + dy * sw + dx);
          const std::uint16_t c = used[k];
          if (is_free(c)) visit(px + dx, py + dy, k, c);
        }
      continue;
    }
    for (int xx = px - 1; xx <= px + 1; ++xx) {
      if (xx < 0 || xx >= w) continue;
      for (int yy = py - 1; yy <= py + 1; ++yy) {
        if (yy < 0 || yy >= h) continue;
        const std::size_t k = std::size_t(yy) * w + xx;
        const std::uint16_t c = used[k];
        if (is_free(c)) visit(xx, yy, k, c);
      }
    }
  }
  reg_angle = 0.0;
  if (reg_size < angle_min_size) return;
  exact_sums();
  reg_angle = theta();
}

}  // namespace

void region_grow(int x, int y, const Field& f, RegionBuf& reg, int& reg_size, double& reg_angle,
                 std::uint16_t* used, const Tolerance& tol, int angle_min_size) {
  reg_size = 1;
  reg[0] = {x, y};
  std::uint16_t& c0 = used[std::size_t(y) * f.w + x];
  c0 = std::uint16_t(c0 | kUsed);
  // Neighbours in the published order (xx outer, yy inner): the mean angle is updated after
  // each addition, so the order decides borderline memberships.
  if (f.has_units() && tol.prec < 1.4)
    grow_fast(f, reg, reg_size, reg_angle, used, tol, angle_min_size);
  else
    grow_exact(f, reg, reg_size, reg_angle, used, tol.prec);
}

void region2rect(const Pt* reg, int reg_size, const Field& f, double reg_angle, double prec, double p,
                 Rect& rec) {
  double x = 0, y = 0, sum = 0;
  for (int i = 0; i < reg_size; ++i) {
    const double wgt = f.mag_at(std::size_t(reg[i].y) * f.w + reg[i].x);
    x += reg[i].x * wgt;
    y += reg[i].y * wgt;
    sum += wgt;
  }
  if (sum <= 0) fail(ErrorKind::Internal, "lsd: region2rect: weights sum to zero");
  x /= sum;
  y /= sum;
  const double theta = region_theta(reg, reg_size, x, y, f, reg_angle, prec);
  const double dx = std::cos(theta), dy = std::sin(theta);
  double l_min = 0, l_max = 0, w_min = 0, w_max = 0;
  for (int i = 0; i < reg_size; ++i) {
    const double l = (reg[i].x - x) * dx + (reg[i].y - y) * dy;
    const double wv = -(reg[i].x - x) * dy + (reg[i].y - y) * dx;
    if (l > l_max) l_max = l;
    if (l < l_min) l_min = l;
    if (wv > w_max) w_max = wv;
    if (wv < w_min) w_min = wv;
  }
  rec.x1 = x + l_min * dx;
  rec.y1 = y + l_min * dy;
  rec.x2 = x + l_max * dx;
  rec.y2 = y + l_max * dy;
  rec.width = w_max - w_min;
  rec.x = x;
  rec.y = y;
  rec.theta = theta;
  rec.dx = dx;
  rec.dy = dy;
  rec.prec = prec;
  rec.p = p;
  if (rec.width < 1.0) rec.width = 1.0;
}

bool refine(RegionBuf& reg, int& reg_size, const Field& f, double reg_angle, double prec, double p, Rect& rec,
            std::uint16_t* used, double density_th) {
  if (density(reg_size, rec) >= density_th) return true;
  // First try: a tolerance of twice the standard deviation of the angles of the pixels near
  // the seed (closer than the rectangle width), then grow again from the same seed.
  const int sx = reg[0].x, sy = reg[0].y;
  const double ang_c = f.angle(sx, sy);
  double sum = 0, s_sum = 0;
  int n = 0;
  for (int i = 0; i < reg_size; ++i) {
    set_unused(used[std::size_t(reg[i].y) * f.w + reg[i].x]);
    if (dist(sx, sy, reg[i].x, reg[i].y) < rec.width) {
      const double d = angle_diff_signed(f.angle(reg[i].x, reg[i].y), ang_c);
      sum += d;
      s_sum += d * d;
      ++n;
    }
  }
  const double mean = sum / double(n);
  const double tau = 2.0 * std::sqrt((s_sum - 2.0 * mean * sum) / double(n) + mean * mean);
  region_grow(sx, sy, f, reg, reg_size, reg_angle, used, Tolerance(tau), 2);
  if (reg_size < 2) return false;
  region2rect(reg.data(), reg_size, f, reg_angle, prec, p, rec);
  if (density(reg_size, rec) < density_th)
    return reduce_radius(reg, reg_size, f, reg_angle, prec, p, rec, used, density_th);
  return true;
}

}  // namespace dlsd::lsd::detail::DLSD_LSD_ARCH
