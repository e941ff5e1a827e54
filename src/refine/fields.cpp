// Field preprocessing (facts 7.2) and initial orientations (facts 3.2 step 5).
#include <algorithm>
#include <cmath>
#include <numbers>
#include <string>

#include "dlsd/error.hpp"
#include "dlsd/refine/costs.hpp"
#include "dlsd/refine/refine.hpp"

namespace dlsd::refine {
namespace {

constexpr double kPi = std::numbers::pi;

void check_field(ImageView<const float> f, const char* name) {
  if (f.empty()) fail(ErrorKind::Usage, std::string("refine: empty ") + name + " field");
  for (int y = 0; y < f.height; ++y)
    for (int x = 0; x < f.width; ++x)
      if (!std::isfinite(f(x, y)))
        fail(ErrorKind::Input, std::string("refine: non-finite ") + name + " value at pixel (" +
                                   std::to_string(x) + ", " + std::to_string(y) + ")");
}

// DF > flat_above becomes flat_value ("very far"); then 3 constant rings 10, 5, 3 from the
// outside in. The column pass runs last, so the corners take the column value (facts 7.2).
std::vector<double> pad_df(ImageView<const float> df, bool fourth_root, double flat_above,
                           double flat_value) {
  check_field(df, "DF");
  const int w = df.width, h = df.height, pw = w + 2 * kPad, ph = h + 2 * kPad;
  std::vector<double> out(std::size_t(pw) * ph, 0.0);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      double v = df(x, y);
      if (fourth_root) v = std::pow(v, 0.25);
      out[std::size_t(y + kPad) * pw + x + kPad] = v > flat_above ? flat_value : v;
    }
  constexpr double ring[kPad] = {10.0, 5.0, 3.0};
  for (int x = 0; x < pw; ++x)
    for (int k = 0; k < kPad; ++k) {
      out[std::size_t(k) * pw + x] = ring[k];
      out[std::size_t(ph - 1 - k) * pw + x] = ring[k];
    }
  for (int y = 0; y < ph; ++y)
    for (int k = 0; k < kPad; ++k) {
      out[std::size_t(y) * pw + k] = ring[k];
      out[std::size_t(y) * pw + pw - 1 - k] = ring[k];
    }
  return out;
}

// Circular distance of two angles, in [0, pi].
double circ_dist(double a, double b) {
  return std::abs(std::remainder(a - b, 2 * kPi));
}

}  // namespace

Fields::Fields(ImageView<const float> df, ImageView<const float> af, bool fourth_root, double flat_above,
               double flat_value)
    : w_(df.width), h_(df.height), df_pad_(pad_df(df, fourth_root, flat_above, flat_value)) {
  check_field(af, "AF");
  if (af.width != w_ || af.height != h_)
    fail(ErrorKind::Usage, "refine: DF is " + std::to_string(w_) + "x" + std::to_string(h_) + " but AF is " +
                               std::to_string(af.width) + "x" + std::to_string(af.height));
  cos_.resize(std::size_t(w_) * h_);
  sin_.resize(cos_.size());
  for (int y = 0; y < h_; ++y)
    for (int x = 0; x < w_; ++x) {
      const double a = af(x, y);
      cos_[std::size_t(y) * w_ + x] = std::cos(a);
      sin_[std::size_t(y) * w_ + x] = std::sin(a);
    }
}

void Fields::df(double x, double y, double* f, double* dfdx, double* dfdy) const {
  // The interpolator converts floor(coordinate) to int: keep NaN and huge values out of it. Beyond
  // the padded grid every read is clamped to the border anyway, so the clamp changes nothing.
  constexpr double kFar = 1e7;
  x = x > -kFar ? std::min(x, kFar) : -kFar;  // NaN goes to -kFar
  y = y > -kFar ? std::min(y, kFar) : -kFar;
  // Grid indices clamped to the padded grid, as ceres::Grid2D::GetValue does.
  const int pw = w_ + 2 * kPad, ph = h_ + 2 * kPad;
  const int row = int(std::floor(y)), col = int(std::floor(x));
  int cols[4], rows[4];
  for (int k = 0; k < 4; ++k) {
    cols[k] = std::clamp(col - 1 + k + kPad, 0, pw - 1);
    rows[k] = std::clamp(row - 1 + k + kPad, 0, ph - 1);
  }
  // Catmull-Rom segment through p1, p2 (Ceres' CubicHermiteSpline, same operation order).
  auto spline = [](double p0, double p1, double p2, double p3, double t, double* v, double* dv) {
    const double a = 0.5 * (-p0 + 3.0 * p1 - 3.0 * p2 + p3);
    const double b = 0.5 * (2.0 * p0 - 5.0 * p1 + 4.0 * p2 - p3);
    const double c = 0.5 * (-p0 + p2);
    *v = p1 + t * (c + t * (b + t * a));
    if (dv) *dv = c + t * (2.0 * b + 3.0 * a * t);
  };
  const double tc = x - col, tr = y - row;
  double fr[4], dfr[4];  // along each row: value and d/dx
  for (int k = 0; k < 4; ++k) {
    const double* g = df_pad_.data() + std::size_t(rows[k]) * pw;
    spline(g[cols[0]], g[cols[1]], g[cols[2]], g[cols[3]], tc, &fr[k], &dfr[k]);
  }
  spline(fr[0], fr[1], fr[2], fr[3], tr, f, dfdy);
  double dx;
  spline(dfr[0], dfr[1], dfr[2], dfr[3], tr, &dx, nullptr);
  if (dfdx) *dfdx = dx;
}

void Fields::angle(double x, double y, double* c, double* s) const {
  // NaN-safe clamp: a NaN coordinate reads pixel (0, 0) rather than memory out of bounds.
  x = x > 0 ? std::min(x, double(w_ - 1)) : 0.0;
  y = y > 0 ? std::min(y, double(h_ - 1)) : 0.0;
  const std::size_t i = std::size_t(std::round(y)) * w_ + std::size_t(std::round(x));
  *c = cos_[i];
  *s = sin_[i];
}

std::vector<double> line_orientations(ImageView<const float> af, const Segments& segs) {
  check_field(af, "AF");
  std::vector<double> out(segs.size());
  for (std::size_t i = 0; i < segs.size(); ++i) {
    const Segment& s = segs[i];
    double sc = 0, ss = 0;
    for (int k = 0; k < 10; ++k) {
      const double t = k / 9.0;                             // numpy linspace(0, 1, 10)
      double x = std::nearbyint(s.x1 + t * (s.x2 - s.x1));  // half to even (default rounding mode)
      double y = std::nearbyint(s.y1 + t * (s.y2 - s.y1));
      x = std::clamp(std::isfinite(x) ? x : 0.0, 0.0, double(af.width - 1));
      y = std::clamp(std::isfinite(y) ? y : 0.0, 0.0, double(af.height - 1));
      const double a = af(int(x), int(y));
      sc += std::cos(a);
      ss += std::sin(a);
    }
    const double mean = std::atan2(ss, sc);
    double phi = std::fmod(std::atan2(s.y2 - s.y1, s.x2 - s.x1), kPi);
    if (phi < 0) phi += kPi;
    out[i] = circ_dist(phi, mean) <= circ_dist(phi - kPi, mean) ? phi : phi - kPi;
  }
  return out;
}

}  // namespace dlsd::refine
