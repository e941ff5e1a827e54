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
    const double wgt = f.mag[std::size_t(reg[i].y) * f.w + reg[i].x];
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
bool reduce_radius(Buf<Pt>& reg, int& reg_size, const Field& f, double reg_angle, double prec, double p,
                   Rect& rec, std::uint8_t* used, double density_th) {
  double dens = density(reg_size, rec);
  if (dens >= density_th) return true;
  const double xc = reg[0].x, yc = reg[0].y;
  double rad = std::max(dist(xc, yc, rec.x1, rec.y1), dist(xc, yc, rec.x2, rec.y2));
  while (dens < density_th) {
    rad *= 0.75;
    for (int i = 0; i < reg_size; ++i)
      if (dist(xc, yc, reg[i].x, reg[i].y) > rad) {
        used[std::size_t(reg[i].y) * f.w + reg[i].x] = kNotUsed;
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
void grow_exact(const Field& f, Buf<Pt>& reg, int& reg_size, double& reg_angle, std::uint8_t* used,
                double prec) {
  const int w = f.w, h = f.h;
  double sumdx = std::cos(reg_angle), sumdy = std::sin(reg_angle);
  for (int i = 0; i < reg_size; ++i) {
    const int px = reg[std::size_t(i)].x, py = reg[std::size_t(i)].y;
    for (int xx = px - 1; xx <= px + 1; ++xx) {
      if (xx < 0 || xx >= w) continue;
      for (int yy = py - 1; yy <= py + 1; ++yy) {
        if (yy < 0 || yy >= h) continue;
        const std::size_t k = std::size_t(yy) * w + xx;
        if (used[k] != kNotUsed) continue;
        const double a = f.ang[k];
        if (!aligned(a, reg_angle, prec)) continue;
        used[k] = kUsed;
        reg[std::size_t(reg_size++)] = {xx, yy};
        sumdx += std::cos(a);
        sumdy += std::sin(a);
        reg_angle = std::atan2(sumdy, sumdx);
      }
    }
  }
}

// Same decisions without trigonometry: with S = (sum cos, sum sin) and the candidate's unit
// vector u, the angle between them is within prec (< pi/2) iff dot(S,u) > 0 and
// |cross(S,u)| <= dot(S,u) tan(prec). Only when that is within a relative 1e-9 of the border
// is the published test evaluated (with atan2 of the current sums), so the decisions are the
// published ones; the sums use u instead of (cos a, sin a), equal to the last bit or two.
void grow_fast(const Field& f, Buf<Pt>& reg, int& reg_size, double& reg_angle, std::uint8_t* used,
               double prec) {
  const int w = f.w, h = f.h;
  const double tp = std::tan(prec);
  const std::size_t k0 = std::size_t(reg[0].y) * w + reg[0].x;
  double sx = f.u[2 * k0], sy = f.u[2 * k0 + 1];
  double theta = reg_angle;  // the published mean angle, valid when !stale
  bool stale = false;
  // One candidate (xx, yy) at index k, not yet used and with a defined angle.
  auto visit = [&](int xx, int yy, std::size_t k) {
    const double ux = f.u[2 * k], uy = f.u[2 * k + 1];
    const double dot = sx * ux + sy * uy, cr = sx * uy - sy * ux;
    const double tol = 1e-9 * (std::fabs(sx) + std::fabs(sy));
    const double lhs = std::fabs(cr) - dot * tp;
    bool ok;
    if (dot > tol && std::fabs(lhs) > tol * (1.0 + tp)) [[likely]]
      ok = lhs < 0;
    else if (dot < -tol)
      ok = false;
    else {
      if (stale) theta = std::atan2(sy, sx), stale = false;
      ok = aligned(f.ang[k], theta, prec);
    }
    // Branch-free addition: the outcome is close to a coin flip for the candidates.
    const double m = ok ? 1.0 : 0.0;
    used[k] = ok ? kUsed : kNotUsed;
    reg[std::size_t(reg_size)] = {xx, yy};
    reg_size += int(ok);
    sx += m * ux;
    sy += m * uy;
    stale = stale || ok;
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
          if (used[k] == kNotUsed) visit(px + dx, py + dy, k);
        }
      continue;
    }
    for (int xx = px - 1; xx <= px + 1; ++xx) {
      if (xx < 0 || xx >= w) continue;
      for (int yy = py - 1; yy <= py + 1; ++yy) {
        if (yy < 0 || yy >= h) continue;
        const std::size_t k = std::size_t(yy) * w + xx;
        if (used[k] == kNotUsed) visit(xx, yy, k);
      }
    }
  }
  reg_angle = stale ? std::atan2(sy, sx) : theta;
}

}  // namespace

void region_grow(int x, int y, const Field& f, Buf<Pt>& reg, int& reg_size, double& reg_angle,
                 std::uint8_t* used, double prec) {
  reg_size = 1;
  reg[0] = {x, y};
  reg_angle = f.angle(x, y);
  used[std::size_t(y) * f.w + x] = kUsed;
  // Neighbours in the published order (xx outer, yy inner): the mean angle is updated after
  // each addition, so the order decides borderline memberships.
  if (f.u && prec < 1.4)
    grow_fast(f, reg, reg_size, reg_angle, used, prec);
  else
    grow_exact(f, reg, reg_size, reg_angle, used, prec);
}

void region2rect(const Pt* reg, int reg_size, const Field& f, double reg_angle, double prec, double p,
                 Rect& rec) {
  double x = 0, y = 0, sum = 0;
  for (int i = 0; i < reg_size; ++i) {
    const double wgt = f.mag[std::size_t(reg[i].y) * f.w + reg[i].x];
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

bool refine(Buf<Pt>& reg, int& reg_size, const Field& f, double reg_angle, double prec, double p, Rect& rec,
            std::uint8_t* used, double density_th) {
  if (density(reg_size, rec) >= density_th) return true;
  // First try: a tolerance of twice the standard deviation of the angles of the pixels near
  // the seed (closer than the rectangle width), then grow again from the same seed.
  const int sx = reg[0].x, sy = reg[0].y;
  const double ang_c = f.angle(sx, sy);
  double sum = 0, s_sum = 0;
  int n = 0;
  for (int i = 0; i < reg_size; ++i) {
    used[std::size_t(reg[i].y) * f.w + reg[i].x] = kNotUsed;
    if (dist(sx, sy, reg[i].x, reg[i].y) < rec.width) {
      const double d = angle_diff_signed(f.angle(reg[i].x, reg[i].y), ang_c);
      sum += d;
      s_sum += d * d;
      ++n;
    }
  }
  const double mean = sum / double(n);
  const double tau = 2.0 * std::sqrt((s_sum - 2.0 * mean * sum) / double(n) + mean * mean);
  region_grow(sx, sy, f, reg, reg_size, reg_angle, used, tau);
  if (reg_size < 2) return false;
  region2rect(reg.data(), reg_size, f, reg_angle, prec, p, rec);
  if (density(reg_size, rec) < density_th)
    return reduce_radius(reg, reg_size, f, reg_angle, prec, p, rec, used, density_th);
  return true;
}

}  // namespace dlsd::lsd::detail::DLSD_LSD_ARCH
