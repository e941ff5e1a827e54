// Rasterizer against a brute-force oracle (every pixel against every segment) and against
// hand-computed values.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <random>

#include "dlsd/error.hpp"
#include "dlsd/gt/rasterize.hpp"

namespace {

using dlsd::Segment;
using dlsd::Segments;
using dlsd::gt::AngleMode;
using dlsd::gt::rasterize;
using dlsd::gt::RasterOptions;
constexpr double kPi = std::numbers::pi;

// Independent oracle: closest point by projecting on the infinite line, then taking the nearer
// endpoint when the projection falls outside.
double brute_dist(const Segment& s, double x, double y) {
  const double dx = s.x2 - s.x1, dy = s.y2 - s.y1, l2 = dx * dx + dy * dy;
  const double da = std::hypot(x - s.x1, y - s.y1), db = std::hypot(x - s.x2, y - s.y2);
  if (l2 == 0) return da;
  const double t = ((x - s.x1) * dx + (y - s.y1) * dy) / l2;
  if (t <= 0) return da;
  if (t >= 1) return db;
  return std::abs((x - s.x1) * dy - (y - s.y1) * dx) / std::sqrt(l2);
}

Segments random_segments(std::mt19937& rng, int n, int w, int h) {
  std::uniform_real_distribution<double> ux(-20, w + 20), uy(-20, h + 20), ul(0, 60), ua(-kPi, kPi);
  Segments s;
  for (int i = 0; i < n; ++i) {
    const double x = ux(rng), y = uy(rng), l = (i % 17 == 0) ? 0.0 : ul(rng), a = ua(rng);
    if (i % 11 == 0)  // axis-aligned and on integer coordinates
      s.push_back(
          {std::round(x), std::round(y), std::round(x) + (i % 2 ? l : 0), std::round(y) + (i % 2 ? 0 : l)});
    else
      s.push_back({x, y, x + l * std::cos(a), y + l * std::sin(a)});
  }
  return s;
}

void expect_matches_brute(const Segments& segs, int w, int h, double r) {
  RasterOptions opt;
  opt.max_dist = r;
  const auto ras = rasterize(segs, w, h, opt);
  int near = 0;
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      double best = std::numeric_limits<double>::infinity();
      int bi = -1;
      for (std::size_t i = 0; i < segs.size(); ++i) {
        const double d = brute_dist(segs[i], x, y);
        if (d < best) best = d, bi = int(i);
      }
      const double expect = r > 0 ? std::min(best, r) : best;
      ASSERT_NEAR(ras.df(x, y), expect, 1e-4) << "pixel " << x << "," << y;
      if (r <= 0 || best < r - 1e-6) {
        ++near;
        ASSERT_GE(ras.index(x, y), 0);
        // The index may differ from bi only on an exact tie.
        const double dsel = brute_dist(segs[std::size_t(ras.index(x, y))], x, y);
        ASSERT_NEAR(dsel, best, 1e-6) << "pixel " << x << "," << y << " oracle " << bi;
        ASSERT_FLOAT_EQ(ras.af(x, y), dlsd::gt::angle_mod_pi(segs[std::size_t(ras.index(x, y))].angle()));
      } else if (best > r + 1e-6) {
        ASSERT_EQ(ras.index(x, y), -1);
      }
    }
  EXPECT_GT(near, 0);
}

TEST(Rasterize, MatchesBruteForceBounded) {
  std::mt19937 rng(1);
  for (double r : {1.0, 5.0, 16.0}) expect_matches_brute(random_segments(rng, 60, 97, 73), 97, 73, r);
}

TEST(Rasterize, MatchesBruteForceUnbounded) {
  std::mt19937 rng(2);
  expect_matches_brute(random_segments(rng, 25, 41, 37), 41, 37, 0.0);
  // Segments entirely outside the image still count.
  expect_matches_brute({{-100, -50, -80, -60}, {300, 10, 310, 90}}, 30, 20, 0.0);
}

TEST(Rasterize, HandValues) {
  // Horizontal segment y = 10 from x = 5 to 25 in a 40x30 image; pixel centres are integers.
  const Segments s{{5, 10, 25, 10}};
  RasterOptions opt;
  opt.max_dist = 5;
  const auto r = rasterize(s, 40, 30, opt);
  EXPECT_FLOAT_EQ(r.df(15, 10), 0.0f);
  EXPECT_FLOAT_EQ(r.df(15, 13), 3.0f);
  EXPECT_FLOAT_EQ(r.df(28, 14), 5.0f);  // exactly r away from the endpoint: reported as r
  EXPECT_FLOAT_EQ(r.df(28, 12), float(std::hypot(3.0, 2.0)));
  EXPECT_FLOAT_EQ(r.df(15, 20), 5.0f);  // beyond r
  EXPECT_EQ(r.index(15, 20), -1);
  EXPECT_FLOAT_EQ(r.af(15, 13), 0.0f);
  // Reversed direction: the angle is taken mod pi, so it is still 0.
  EXPECT_FLOAT_EQ(rasterize({{25, 10, 5, 10}}, 40, 30, opt).af(15, 12), 0.0f);
  // Vertical: pi/2; y down, so (0,0)->(1,1) is +pi/4 and (0,0)->(1,-1) is 3pi/4.
  EXPECT_NEAR(rasterize({{10, 0, 10, 29}}, 40, 30, opt).af(12, 5), kPi / 2, 1e-6);
  EXPECT_NEAR(rasterize({{0, 0, 20, 20}}, 40, 30, opt).af(10, 11), kPi / 4, 1e-6);
  EXPECT_NEAR(rasterize({{0, 20, 20, 0}}, 40, 30, opt).af(10, 11), 3 * kPi / 4, 1e-6);
  // Slightly below horizontal (angle -> pi - eps) stays in [0, pi).
  const float a = rasterize({{0, 10, 39, 10.001}}, 40, 30, opt).af(20, 10);
  const float b = rasterize({{0, 10.001, 39, 10}}, 40, 30, opt).af(20, 10);
  EXPECT_GE(a, 0.0f);
  EXPECT_LT(b, float(kPi));
  EXPECT_NEAR(b, kPi - 0.001 / 39, 1e-5);
}

TEST(Rasterize, OffsetNormalAngles) {
  // Beyond the endpoint of a horizontal segment, the reference's angle is perpendicular to
  // the offset towards that endpoint.
  RasterOptions opt;
  opt.max_dist = 8;
  opt.angle = AngleMode::OffsetNormal;
  const auto r = rasterize({{5, 10, 25, 10}}, 40, 30, opt);
  EXPECT_NEAR(r.af(15, 13), 0.0, 1e-6);          // beside: same as the segment angle
  EXPECT_NEAR(r.af(15, 10), 0.0, 1e-6);          // on it: falls back to the segment angle
  EXPECT_NEAR(r.af(29, 10), kPi / 2, 1e-6);      // on the extension: offset horizontal
  EXPECT_NEAR(r.af(28, 13), 3 * kPi / 4, 1e-6);  // offset (-3, -3): atan2 -3pi/4 + pi/2 -> 3pi/4
}

TEST(Rasterize, EmptyAndBands) {
  RasterOptions opt;
  opt.max_dist = 5;
  const auto e = rasterize({}, 8, 6, opt);
  for (float v : e.df.vec()) EXPECT_EQ(v, 5.0f);
  // Bands reproduce the full raster.
  std::mt19937 rng(3);
  const Segments s = random_segments(rng, 30, 50, 40);
  const auto full = rasterize(s, 50, 40, opt);
  std::vector<float> df(50 * 13), af(50 * 13);
  dlsd::gt::rasterize_rows(s, 50, 40, 20, 33, opt, df.data(), af.data(), nullptr);
  for (int y = 20; y < 33; ++y)
    for (int x = 0; x < 50; ++x) {
      EXPECT_EQ(df[std::size_t(y - 20) * 50 + x], full.df(x, y));
      EXPECT_EQ(af[std::size_t(y - 20) * 50 + x], full.af(x, y));
    }
}

TEST(Rasterize, RejectsBadInput) {
  EXPECT_THROW(rasterize({}, 0, 5), dlsd::Error);
  RasterOptions opt;
  opt.max_dist = std::nan("");
  EXPECT_THROW(rasterize({}, 5, 5, opt), dlsd::Error);
  EXPECT_THROW(rasterize({{0, 0, std::nan(""), 1}}, 5, 5), dlsd::Error);
  float buf[10];
  EXPECT_THROW(dlsd::gt::rasterize_rows({}, 5, 5, 3, 7, {}, buf, buf, nullptr), dlsd::Error);
}

}  // namespace
