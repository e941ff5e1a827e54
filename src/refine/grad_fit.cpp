// Sub-pixel line fit to the image gradient (grad_fit.hpp explains the why and the estimator).
#include "dlsd/refine/grad_fit.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <string>

#include "blurred_read.hpp"
#include "dlsd/error.hpp"
#include "dlsd/gaussian_blur.hpp"

namespace dlsd::refine {
namespace {

// The geometry of one segment in its original frame, and the pixel access along its major axis
// (x for a line closer to horizontal, y otherwise): pixel (M, m) is (x, y) or (y, x).
struct Frame {
  double cx, cy, ux, uy, nx, ny, half;
  bool major_is_x;
};

// The gradient as the fit reads it: stored planes (ImageGradient), or the central differences
// of the blurred image computed where they are read (the same values as smoothed_gradient's).
struct PlanesRead {
  const ImageGradient& g;
  int width() const { return g.gx.width(); }
  int height() const { return g.gx.height(); }
  float gx(int x, int y) const { return g.gx(x, y); }
  float gy(int x, int y) const { return g.gy(x, y); }
};
struct Crossings {
  std::vector<double> t, o;  // along-line and normal coordinates in the original frame
  int columns = 0;           // columns (or rows) looked at
};

// Edge crossings of the columns around the line o = a + b t of frame F (step 1 of the header).
template <class G>
Crossings measure(const G& g, const Frame& F, double a, double b, double polarity, const GradFitOptions& o) {
  Crossings out;
  const int W = g.width(), H = g.height();
  // The current line: point c + a n, direction u + b n (not normalized: t stays the original t).
  const double px = F.cx + a * F.nx, py = F.cy + a * F.ny;
  const double dx = F.ux + b * F.nx, dy = F.uy + b * F.ny;
  const double da = F.major_is_x ? dx : dy, db = F.major_is_x ? dy : dx;  // direction (major, minor)
  const double pa = F.major_is_x ? px : py, pb = F.major_is_x ? py : px;
  if (std::abs(da) < 1e-9) return out;
  const double T = F.half - o.end_margin;
  const double norm = std::hypot(dx, dy);
  // Normal distance of (M, k) to the line is |k - m_l(M)| * |da| / norm.
  const double win = o.search * norm / std::abs(da);
  const int n_major = F.major_is_x ? W : H, n_minor = F.major_is_x ? H : W;
  const double M0 = pa - std::abs(da) * T, M1 = pa + std::abs(da) * T;  // t in [-T, T] (|d| ~ 1)
  auto gn = [&](int M, int k) {
    const int x = F.major_is_x ? M : k, y = F.major_is_x ? k : M;
    return polarity * (F.nx * g.gx(x, y) + F.ny * g.gy(x, y));
  };
  for (int M = std::max(0, int(std::ceil(M0))); M <= std::min(n_major - 1, int(std::floor(M1))); ++M) {
    ++out.columns;
    const double ml = pb + (M - pa) * db / da;
    const int k0 = std::max(1, int(std::ceil(ml - win))),
              k1 = std::min(n_minor - 2, int(std::floor(ml + win)));
    int best = -1;
    double gbest = 0;
    for (int k = k0; k <= k1; ++k)
      if (const double v = gn(M, k); v > gbest) gbest = v, best = k;
    if (best < 0) continue;
    const double gm = gn(M, best - 1), gp = gn(M, best + 1);
    if (!(gm > 0 && gp > 0 && gm <= gbest && gp <= gbest)) continue;  // not a positive local max
    // Log-parabola through the three samples: exact for a Gaussian profile.
    const double lm = std::log(gm), l0 = std::log(gbest), lp = std::log(gp), den = lm - 2 * l0 + lp;
    const double delta = den < -1e-12 ? std::clamp(0.5 * (lm - lp) / den, -0.5, 0.5) : 0.0;
    const double qx = F.major_is_x ? M : best + delta, qy = F.major_is_x ? best + delta : M;
    out.t.push_back(F.ux * (qx - F.cx) + F.uy * (qy - F.cy));
    out.o.push_back(F.nx * (qx - F.cx) + F.ny * (qy - F.cy));
  }
  return out;
}

// Steps 2 and 3: robust line fit of the crossings fused with the prior (a, b) ~ N(0, P^-1).
bool fuse(const Crossings& c, double half, const GradFitOptions& o, double& a, double& b) {
  const std::size_t n = c.t.size();
  std::vector<double> w(n, 1.0);
  double fa = 0, fb = 0;  // the data-only fit (for the Huber weights)
  double s11 = 0, s12 = 0, s22 = 0, r1 = 0, r2 = 0;
  for (int it = 0; it < 4; ++it) {
    s11 = s12 = s22 = r1 = r2 = 0;
    for (std::size_t k = 0; k < n; ++k) {
      s11 += w[k], s12 += w[k] * c.t[k], s22 += w[k] * c.t[k] * c.t[k];
      r1 += w[k] * c.o[k], r2 += w[k] * c.t[k] * c.o[k];
    }
    const double det = s11 * s22 - s12 * s12;
    if (!(det > 1e-9 * s11 * s22) || s11 <= 0) return false;
    fa = (s22 * r1 - s12 * r2) / det, fb = (s11 * r2 - s12 * r1) / det;
    for (std::size_t k = 0; k < n; ++k) {
      const double r = std::abs(c.o[k] - fa - fb * c.t[k]);
      w[k] = r <= o.huber ? 1.0 : o.huber / r;
    }
  }
  double sw = 0, swr2 = 0;
  for (std::size_t k = 0; k < n; ++k) {
    const double r = c.o[k] - fa - fb * c.t[k];
    sw += w[k], swr2 += w[k] * r * r;
  }
  const double s2 = std::max(swr2 / std::max(sw - 2, 1.0), 1e-4);
  const double p = 1.0 / (o.prior_sigma * o.prior_sigma);
  const double A11 = s11 / s2 + p, A12 = s12 / s2, A22 = s22 / s2 + p * half * half;
  const double B1 = r1 / s2, B2 = r2 / s2, det = A11 * A22 - A12 * A12;
  a = (A22 * B1 - A12 * B2) / det, b = (A11 * B2 - A12 * B1) / det;
  return std::isfinite(a) && std::isfinite(b);
}

// Sign of the gradient across the line: + when n . grad > 0 along it (nearest pixels).
template <class G>
double polarity_of(const G& g, const Frame& F) {
  double s = 0;
  const int steps = std::max(1, int(2 * F.half));
  for (int i = 0; i <= steps; ++i) {
    const double t = -F.half + 2 * F.half * i / steps;
    const int x = int(std::lround(F.cx + t * F.ux)), y = int(std::lround(F.cy + t * F.uy));
    if (x < 0 || y < 0 || x >= g.width() || y >= g.height()) continue;
    s += F.nx * g.gx(x, y) + F.ny * g.gy(x, y);
  }
  return s > 0 ? 1.0 : s < 0 ? -1.0 : 0.0;
}

}  // namespace

void GradFitOptions::validate() const {
  auto bad = [](double v, double lo, double hi) { return !(v >= lo && v <= hi); };
  auto need = [](bool ok, const std::string& what) {
    if (!ok) fail(ErrorKind::Usage, "GradFitOptions." + what);
  };
  need(!bad(sigma, 0, 10), "sigma out of [0, 10]: " + std::to_string(sigma));
  need(!bad(search, 0.5, 10), "search out of [0.5, 10]: " + std::to_string(search));
  need(!bad(end_margin, 0, 100), "end_margin out of [0, 100]: " + std::to_string(end_margin));
  need(!bad(huber, 1e-3, 100), "huber out of [0.001, 100]: " + std::to_string(huber));
  need(!bad(prior_sigma, 1e-3, 100), "prior_sigma out of [0.001, 100]: " + std::to_string(prior_sigma));
  need(iterations >= 1 && iterations <= 20, "iterations out of [1, 20]: " + std::to_string(iterations));
  need(min_crossings >= 3, "min_crossings below 3: " + std::to_string(min_crossings));
  need(!bad(min_crossing_fraction, 0, 1),
       "min_crossing_fraction out of [0, 1]: " + std::to_string(min_crossing_fraction));
  need(!bad(max_shift, 0, 100), "max_shift out of [0, 100]: " + std::to_string(max_shift));
  need(!bad(max_turn_deg, 0, 90), "max_turn_deg out of [0, 90]: " + std::to_string(max_turn_deg));
}

ImageGradient smoothed_gradient(ImageView<const std::uint8_t> gray, double sigma) {
  if (gray.empty()) fail(ErrorKind::Usage, "smoothed_gradient: empty image");
  if (!(sigma >= 0 && sigma <= 10)) fail(ErrorKind::Usage, "smoothed_gradient: sigma out of [0, 10]");
  const Image<float> I = gaussian_blur(gray, sigma);
  const BlurredRead b{I.view()};
  const int W = I.width(), H = I.height();
  ImageGradient g{Image<float>(W, H), Image<float>(W, H)};
  for (int y = 0; y < H; ++y)
    for (int x = 0; x < W; ++x) g.gx(x, y) = b.gx(x, y), g.gy(x, y) = b.gy(x, y);
  return g;
}

namespace {

template <class G>
GradFitResult fit(const G& g, const Segments& segs, const GradFitOptions& opt) {
  GradFitResult out;
  out.lines = segs;
  out.fit.assign(segs.size(), 0);
  for (std::size_t i = 0; i < segs.size(); ++i) {
    const Segment& s = segs[i];
    if (!std::isfinite(s.x1) || !std::isfinite(s.y1) || !std::isfinite(s.x2) || !std::isfinite(s.y2))
      fail(ErrorKind::Input, "fit_to_image_gradient: segment " + std::to_string(i) + " is not finite");
    const double len = s.length();
    // Far outside any image (also keeps the int conversions below defined): kept.
    const double far = 1e6 + g.width() + g.height();
    if (len <= 2 * opt.end_margin + 2 ||
        std::max({std::abs(s.x1), std::abs(s.y1), std::abs(s.x2), std::abs(s.y2)}) > far)
      continue;
    const Point2 c = s.mid();
    const double ux = (s.x2 - s.x1) / len, uy = (s.y2 - s.y1) / len;
    const Frame F{c.x, c.y, ux, uy, -uy, ux, 0.5 * len, std::abs(ux) >= std::abs(uy)};
    const double pol = polarity_of(g, F);
    if (pol == 0) continue;
    double a = 0, b = 0;
    bool ok = true;
    for (int it = 0; it < opt.iterations && ok; ++it) {
      const Crossings cr = measure(g, F, a, b, pol, opt);
      const int n = int(cr.t.size());
      ok = n >= opt.min_crossings && n >= opt.min_crossing_fraction * cr.columns &&
           fuse(cr, F.half, opt, a, b);
    }
    const double turn = std::atan(std::abs(b));
    if (!ok || std::abs(a) > opt.max_shift || turn > opt.max_turn_deg * std::numbers::pi / 180.0) continue;
    // The original endpoints projected onto the line c + a n + tau (u + b n).
    const double dx = F.ux + b * F.nx, dy = F.uy + b * F.ny, dn = std::hypot(dx, dy);
    const double ex = dx / dn, ey = dy / dn, px = F.cx + a * F.nx, py = F.cy + a * F.ny;
    auto onto = [&](double x, double y, double& ox, double& oy) {
      const double t = (x - px) * ex + (y - py) * ey;
      ox = px + t * ex, oy = py + t * ey;
    };
    Segment r;
    onto(s.x1, s.y1, r.x1, r.y1);
    onto(s.x2, s.y2, r.x2, r.y2);
    out.lines[i] = r;
    out.fit[i] = 1;
  }
  return out;
}

}  // namespace

GradFitResult fit_to_image_gradient(const ImageGradient& g, const Segments& segs, const GradFitOptions& opt) {
  opt.validate();
  if (g.gx.empty() || g.gx.width() != g.gy.width() || g.gx.height() != g.gy.height())
    fail(ErrorKind::Usage, "fit_to_image_gradient: empty or mismatched gradient");
  return fit(PlanesRead{g}, segs, opt);
}

GradFitResult fit_to_blurred_image(ImageView<const float> blurred, const Segments& segs,
                                   const GradFitOptions& opt) {
  opt.validate();
  if (blurred.empty()) fail(ErrorKind::Usage, "fit_to_blurred_image: empty image");
  return fit(BlurredRead{blurred}, segs, opt);
}

GradFitResult fit_to_image_gradient(ImageView<const std::uint8_t> gray, const Segments& segs,
                                    const GradFitOptions& opt) {
  opt.validate();
  if (gray.empty()) fail(ErrorKind::Usage, "fit_to_image_gradient: empty image");
  const Image<float> I = gaussian_blur(gray, opt.sigma);
  return fit_to_blurred_image(I.view(), segs, opt);
}

}  // namespace dlsd::refine
