// The end extension (dlsd/refine/extend.hpp) on rendered polygons with exact distance fields:
// a side cut short must grow back to its corners and no further, at 10 and 100 grey levels and at
// sub-pixel positions; it must stop where the DF has no line, keep to its cap, leave noise almost
// alone, keep count and endpoint order, and reject bad input.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <random>
#include <vector>

#include "dlsd/error.hpp"
#include "dlsd/gaussian_blur.hpp"
#include "dlsd/refine/extend.hpp"

namespace dlsd::refine {
namespace {

struct P {
  double x, y;
};

bool inside(const std::vector<P>& poly, double x, double y) {  // convex, either orientation
  int sign = 0;
  for (std::size_t i = 0; i < poly.size(); ++i) {
    const P &a = poly[i], &b = poly[(i + 1) % poly.size()];
    const double c = (b.x - a.x) * (y - a.y) - (b.y - a.y) * (x - a.x);
    const int s = c > 0 ? 1 : c < 0 ? -1 : 0;
    if (s != 0 && sign != 0 && s != sign) return false;
    if (s != 0) sign = s;
  }
  return true;
}

// The polygon (grey fg on bg) with 8 x 8 supersampled area coverage, rounded to 8 bits, plus
// Gaussian noise of `noise` grey levels.
Image<std::uint8_t> render(const std::vector<P>& poly, int w, int h, int bg, int fg, double noise = 0) {
  Image<std::uint8_t> img(w, h);
  std::mt19937_64 rng(7);
  std::normal_distribution<double> n(0, 1);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      int in = 0;
      for (int j = 0; j < 8; ++j)
        for (int i = 0; i < 8; ++i) in += inside(poly, x - 0.5 + (i + 0.5) / 8, y - 0.5 + (j + 0.5) / 8);
      const double v = bg + (fg - bg) * in / 64.0 + (noise > 0 ? noise * n(rng) : 0.0);
      img(x, y) = std::uint8_t(std::clamp(std::lround(v), 0L, 255L));
    }
  return img;
}

double dist_to_segment(P a, P b, double x, double y) {
  const double ex = b.x - a.x, ey = b.y - a.y;
  const double t = std::clamp(((x - a.x) * ex + (y - a.y) * ey) / (ex * ex + ey * ey), 0.0, 1.0);
  return std::hypot(x - a.x - t * ex, y - a.y - t * ey);
}

// The exact DF of a set of segments, saturated at 5 px as the model's.
Image<float> distance_field(const std::vector<std::pair<P, P>>& lines, int w, int h) {
  Image<float> df(w, h);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      double d = 5;
      for (const auto& [a, b] : lines) d = std::min(d, dist_to_segment(a, b, x, y));
      df(x, y) = float(d);
    }
  return df;
}

std::vector<std::pair<P, P>> sides(const std::vector<P>& poly) {
  std::vector<std::pair<P, P>> out;
  for (std::size_t i = 0; i < poly.size(); ++i) out.push_back({poly[i], poly[(i + 1) % poly.size()]});
  return out;
}

// The side a -> b with `cut` px removed at each end.
Segment cut_side(P a, P b, double cut) {
  const double L = std::hypot(b.x - a.x, b.y - a.y), ux = (b.x - a.x) / L, uy = (b.y - a.y) / L;
  return {a.x + cut * ux, a.y + cut * uy, b.x - cut * ux, b.y - cut * uy};
}

// How far each end of `s` lies short of (positive) or past (negative) the side's ends a and b.
std::pair<double, double> shortfall(const Segment& s, P a, P b) {
  const double L = std::hypot(b.x - a.x, b.y - a.y), ux = (b.x - a.x) / L, uy = (b.y - a.y) / L;
  const double t1 = (s.x1 - a.x) * ux + (s.y1 - a.y) * uy, t2 = (s.x2 - a.x) * ux + (s.y2 - a.y) * uy;
  return {t1, L - t2};
}

// A square of 64 px sides and a rotated one (22 deg), corners off the pixel grid.
std::vector<std::vector<P>> shapes() {
  std::vector<P> rot;
  for (int i = 0; i < 4; ++i) {
    const double a = 22 * std::numbers::pi / 180 + i * std::numbers::pi / 2;
    rot.push_back({60.3 + 45.25 * std::cos(a), 60.8 + 45.25 * std::sin(a)});
  }
  return {{{20.37, 20.71}, {84.37, 20.71}, {84.37, 84.71}, {20.37, 84.71}}, rot};
}

// Each side, cut by 8 px at both ends, grows back to within 2.5 px of its corners (where the
// other side's gradient turns the direction past 22.5 deg) and never past them by more than 0.5 px.
TEST(ExtendEnds, ACutSideGrowsBackToItsCorners) {
  for (const auto& poly : shapes())
    for (int fg : {110, 200}) {  // 10 and 100 grey levels on 100
      const auto img = render(poly, 120, 120, 100, fg);
      const Image<float> blurred = gaussian_blur(img.view(), 0.8);
      const Image<float> df = distance_field(sides(poly), 120, 120);
      Segments segs;
      for (const auto& [a, b] : sides(poly)) segs.push_back(cut_side(a, b, 8));
      const ExtendResult r = extend_ends(blurred.view(), df.view(), 0, segs);
      ASSERT_EQ(r.lines.size(), segs.size());
      for (std::size_t i = 0; i < segs.size(); ++i) {
        const auto [a, b] = sides(poly)[i];
        const auto [s1, s2] = shortfall(r.lines[i], a, b);
        EXPECT_GT(s1, -0.5) << "contrast " << fg - 100 << " side " << i;
        EXPECT_GT(s2, -0.5) << "contrast " << fg - 100 << " side " << i;
        EXPECT_LT(s1, 2.5) << "contrast " << fg - 100 << " side " << i;
        EXPECT_LT(s2, 2.5) << "contrast " << fg - 100 << " side " << i;
        EXPECT_NEAR(r.gained[i], r.lines[i].length() - segs[i].length(), 1e-9);
        // The ends move along the line: the direction is kept.
        const Segment &s = segs[i], &e = r.lines[i];
        const double cross = (s.x2 - s.x1) * (e.y2 - e.y1) - (s.y2 - s.y1) * (e.x2 - e.x1);
        EXPECT_NEAR(cross / (s.length() * e.length()), 0, 1e-12);
      }
    }
}

// Where the DF has no line the end stays: with the DF of the cut segments themselves, an end may
// move only while the DF is under max_df (2.5 px beyond the segment's end).
TEST(ExtendEnds, StopsWhereTheDfHasNoLine) {
  const auto poly = shapes()[0];
  const auto img = render(poly, 120, 120, 100, 200);
  const Image<float> blurred = gaussian_blur(img.view(), 0.8);
  Segments segs;
  std::vector<std::pair<P, P>> own;
  for (const auto& [a, b] : sides(poly)) {
    segs.push_back(cut_side(a, b, 8));
    own.push_back({{segs.back().x1, segs.back().y1}, {segs.back().x2, segs.back().y2}});
  }
  const Image<float> df = distance_field(own, 120, 120);
  const ExtendResult r = extend_ends(blurred.view(), df.view(), 0, segs);
  for (std::size_t i = 0; i < segs.size(); ++i) {
    EXPECT_LE(r.gained[i], 2 * ExtendOptions{}.max_df) << "side " << i;
    EXPECT_GE(r.gained[i], 2 * (ExtendOptions{}.max_df - ExtendOptions{}.step)) << "side " << i;
  }
  // The DF is read where the segments lie in the fields' frame: offset by 20 px it has no line.
  const ExtendResult off = extend_ends(blurred.view(), df.view(), 20, segs);
  for (double g : off.gained) EXPECT_EQ(g, 0);
}

// On a side 200 px long a 20 px segment in its middle grows by the cap, 0.25 L per end, exactly
// (in whole steps); a cap of 0 keeps it.
TEST(ExtendEnds, KeepsToItsCap) {
  const std::vector<P> poly{{10.4, 30.6}, {230.4, 30.6}, {230.4, 90.6}, {10.4, 90.6}};
  const auto img = render(poly, 240, 120, 60, 180);
  const Image<float> blurred = gaussian_blur(img.view(), 0.8);
  const Image<float> df = distance_field(sides(poly), 240, 120);
  const Segments segs{{110, 30.6, 130, 30.6}};
  const ExtendResult r = extend_ends(blurred.view(), df.view(), 0, segs);
  EXPECT_NEAR(r.lines[0].x1, 105, 1e-9);
  EXPECT_NEAR(r.lines[0].x2, 135, 1e-9);
  ExtendOptions none;
  none.max_extension = 0;
  EXPECT_EQ(extend_ends(blurred.view(), df.view(), 0, segs, none).gained[0], 0);
}

// Segments on pure noise (sigma 10, a DF of 0 everywhere so that only the image decides) gain
// little: the direction test stops a random walk within a step or two.
TEST(ExtendEnds, NoiseBarelyExtends) {
  const auto img = render({{-10, -10}, {-5, -10}, {-5, -5}}, 200, 200, 120, 120, 10);
  const Image<float> blurred = gaussian_blur(img.view(), 0.8);
  Image<float> df(200, 200, 0.0f);
  Segments segs;
  for (int k = 0; k < 60; ++k) {
    const double a = k * 0.37, cx = 40 + (k % 6) * 25, cy = 40 + (k / 6) * 12;
    segs.push_back(
        {cx - 10 * std::cos(a), cy - 10 * std::sin(a), cx + 10 * std::cos(a), cy + 10 * std::sin(a)});
  }
  const ExtendResult r = extend_ends(blurred.view(), df.view(), 0, segs);
  double mean = 0;
  for (double g : r.gained) mean += g / double(segs.size());
  EXPECT_LT(mean, 1.0);
}

// Count and endpoint order kept, segments outside or too short kept as they are, bad input refused.
TEST(ExtendEnds, KeepsOrderAndRejectsBadInput) {
  const auto poly = shapes()[0];
  const auto img = render(poly, 120, 120, 100, 200);
  const Image<float> blurred = gaussian_blur(img.view(), 0.8);
  const Image<float> df = distance_field(sides(poly), 120, 120);
  const Segment top = cut_side(poly[0], poly[1], 8);
  const Segment reversed{top.x2, top.y2, top.x1, top.y1};
  const Segments segs{reversed, {5, 5, 6, 5}, {1e9, 1e9, 2e9, 1e9}};
  const ExtendResult r = extend_ends(blurred.view(), df.view(), 0, segs);
  ASSERT_EQ(r.lines.size(), 3u);
  EXPECT_GT(r.lines[0].x1, r.lines[0].x2);  // still right to left
  EXPECT_GT(r.gained[0], 10);
  EXPECT_EQ(r.gained[1], 0);  // under 2 px
  EXPECT_EQ(r.gained[2], 0);  // far outside
  const double nan = std::numeric_limits<double>::quiet_NaN();
  try {
    extend_ends(blurred.view(), df.view(), 0, {{0, 0, nan, 1}});
    ADD_FAILURE() << "a NaN segment was accepted";
  } catch (const Error& e) {
    EXPECT_EQ(e.kind(), ErrorKind::Input);
  }
  const Image<float> small(60, 60, 0.0f);
  EXPECT_THROW(extend_ends(blurred.view(), small.view(), 0, segs), Error);
  EXPECT_THROW(extend_ends({}, df.view(), 0, segs), Error);
  for (auto bad : {&ExtendOptions::step, &ExtendOptions::min_fraction, &ExtendOptions::max_angle_deg,
                   &ExtendOptions::max_df, &ExtendOptions::max_extension, &ExtendOptions::min_gradient}) {
    ExtendOptions o;
    o.*bad = nan;
    EXPECT_THROW(o.validate(), Error);
    o.*bad = -1;
    EXPECT_THROW(o.validate(), Error);
  }
}

}  // namespace
}  // namespace dlsd::refine
