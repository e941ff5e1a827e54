// End extension (extend.hpp explains the why and the rule).
#include "dlsd/refine/extend.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <string>
#include <utility>
#include <vector>

#include "blurred_read.hpp"
#include "dlsd/error.hpp"

namespace dlsd::refine {
namespace {

// read(x, y) at a real point, bilinear between the four pixels around it, the point clamped into
// the W x H image.
template <class Read>
double bilinear(const Read& read, int W, int H, double x, double y) {
  x = std::clamp(x, 0.0, double(W - 1)), y = std::clamp(y, 0.0, double(H - 1));
  const int x0 = std::min(int(x), std::max(W - 2, 0)), y0 = std::min(int(y), std::max(H - 2, 0));
  const int x1 = std::min(x0 + 1, W - 1), y1 = std::min(y0 + 1, H - 1);
  const double fx = x - x0, fy = y - y0;
  return (1 - fy) * ((1 - fx) * read(x0, y0) + fx * read(x1, y0)) +
         fy * ((1 - fx) * read(x0, y1) + fx * read(x1, y1));
}

struct Grad {
  double gx, gy;
};

// The central-difference gradient at (x, y) (step 1 of the header).
Grad gradient_at(const BlurredRead& g, double x, double y) {
  const int W = g.width(), H = g.height();
  return {bilinear([&](int a, int b) { return double(g.gx(a, b)); }, W, H, x, y),
          bilinear([&](int a, int b) { return double(g.gy(a, b)); }, W, H, x, y)};
}

double df_at(ImageView<const float> df, double x, double y) {
  return bilinear([&](int a, int b) { return double(df(a, b)); }, df.width, df.height, x, y);
}

// Step 1 of the header: the segment's polarity (the sign of the sum of n . g at 1 px steps) and
// its median edge strength s n . g. `strength` is scratch space.
std::pair<double, double> polarity_and_strength(const BlurredRead& g, const Segment& s, double nx, double ny,
                                                std::vector<double>& strength) {
  const double len = s.length(), ux = (s.x2 - s.x1) / len, uy = (s.y2 - s.y1) / len;
  strength.clear();
  const int n = std::max(1, int(len));
  double sum = 0;
  for (int k = 0; k <= n; ++k) {
    const double t = len * k / n;
    const Grad q = gradient_at(g, s.x1 + t * ux, s.y1 + t * uy);
    strength.push_back(nx * q.gx + ny * q.gy);
    sum += strength.back();
  }
  const double pol = sum > 0 ? 1.0 : -1.0;
  for (double& e : strength) e *= pol;
  std::nth_element(strength.begin(), strength.begin() + strength.size() / 2, strength.end());
  return {pol, strength[strength.size() / 2]};
}

}  // namespace

void ExtendOptions::validate() const {
  auto need = [](bool ok, const std::string& what, double v) {
    if (!ok) fail(ErrorKind::Usage, "ExtendOptions." + what + ": " + std::to_string(v));
  };
  need(step >= 0.05 && step <= 5, "step out of [0.05, 5]", step);
  need(min_fraction >= 0 && min_fraction <= 1, "min_fraction out of [0, 1]", min_fraction);
  need(max_angle_deg > 0 && max_angle_deg < 90, "max_angle_deg out of (0, 90)", max_angle_deg);
  need(max_df > 0 && max_df <= 100, "max_df out of (0, 100]", max_df);
  need(max_extension >= 0 && max_extension <= 10, "max_extension out of [0, 10]", max_extension);
  need(min_gradient >= 0 && min_gradient <= 1e4, "min_gradient out of [0, 1e4]", min_gradient);
}

ExtendResult extend_ends(ImageView<const float> blurred, ImageView<const float> df, double df_offset,
                         const Segments& segs, const ExtendOptions& opt) {
  opt.validate();
  if (blurred.empty() || df.empty()) fail(ErrorKind::Usage, "extend_ends: empty image or DF");
  if (blurred.width != df.width || blurred.height != df.height)
    fail(ErrorKind::Usage, "extend_ends: the image and the DF differ in size");
  if (!std::isfinite(df_offset)) fail(ErrorKind::Usage, "extend_ends: df_offset is not finite");
  const BlurredRead g{blurred};
  const double tan_max = std::tan(opt.max_angle_deg * std::numbers::pi / 180);
  const double far = 1e6 + blurred.width + blurred.height;
  ExtendResult out{segs, std::vector<double>(segs.size(), 0.0)};
  std::vector<double> strength;
  for (std::size_t i = 0; i < segs.size(); ++i) {
    const Segment& s = segs[i];
    if (!std::isfinite(s.x1) || !std::isfinite(s.y1) || !std::isfinite(s.x2) || !std::isfinite(s.y2))
      fail(ErrorKind::Input, "extend_ends: segment " + std::to_string(i) + " is not finite");
    const double len = s.length();
    if (len < 2 || std::max({std::abs(s.x1), std::abs(s.y1), std::abs(s.x2), std::abs(s.y2)}) > far) continue;
    const double ux = (s.x2 - s.x1) / len, uy = (s.y2 - s.y1) / len, nx = -uy, ny = ux;
    const auto [pol, ref] = polarity_and_strength(g, s, nx, ny, strength);
    if (!(ref >= opt.min_gradient && ref > 0)) continue;
    // Step 2: walk outward from each end (dir -1: before p1, +1: past p2).
    auto walk = [&](double ex, double ey, double dir) {
      const double limit = opt.max_extension * len;
      double reached = 0;
      for (double d = opt.step; d <= limit + 1e-9; d += opt.step) {
        const double x = ex + dir * d * ux, y = ey + dir * d * uy;
        if (x < -0.5 || y < -0.5 || x > blurred.width - 0.5 || y > blurred.height - 0.5) break;
        const Grad q = gradient_at(g, x, y);
        const double e = pol * (nx * q.gx + ny * q.gy), along = std::abs(ux * q.gx + uy * q.gy);
        if (e < opt.min_fraction * ref || along > tan_max * e) break;
        if (!(df_at(df, x + df_offset, y + df_offset) < opt.max_df)) break;
        reached = d;
      }
      return reached;
    };
    const double a = walk(s.x1, s.y1, -1), b = walk(s.x2, s.y2, +1);
    out.lines[i] = {s.x1 - a * ux, s.y1 - a * uy, s.x2 + b * ux, s.y2 + b * uy};
    out.gained[i] = a + b;
  }
  return out;
}

}  // namespace dlsd::refine
