// Homography sampler (facts 5.1): reproducibility and the distribution of each component;
// warps of images, segments and DF/AF fields against direct computation.
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <map>
#include <numbers>

#include "dlsd/error.hpp"
#include "dlsd/gt/homography.hpp"
#include "dlsd/gt/rasterize.hpp"

namespace {

using namespace dlsd::gt;
constexpr double kPi = std::numbers::pi;

HomographyParams only(bool persp, bool scale, bool rot, bool trans) {
  HomographyParams p;
  p.perspective = persp;
  p.scaling = scale;
  p.rotation = rot;
  p.translation = trans;
  return p;
}

Eigen::Vector2d map(const Homography& H, double x, double y) {
  double ox, oy;
  EXPECT_TRUE(apply(H, x, y, ox, oy));
  return {ox, oy};
}

TEST(Homography, SeededAndReproducible) {
  std::mt19937_64 a(7), b(7), c(8);
  const Homography ha = sample_homography(640, 480, a), hb = sample_homography(640, 480, b);
  EXPECT_EQ(ha, hb);
  EXPECT_GT((ha - sample_homography(640, 480, c)).norm(), 1e-6);
}

TEST(Homography, NothingEnabledIsIdentity) {
  std::mt19937_64 rng(1);
  EXPECT_LT(
      (sample_homography(64, 48, rng, only(false, false, false, false)) - Homography::Identity()).norm(),
      1e-9);
}

TEST(Homography, RotationUsesTheReferenceCandidateSet) {
  // Only rotation: H rotates about the patch centre by -angle, angle in {0} U linspace(-1.57,
  // 1.57, 25)[0..23]: 0 has probability 2/25 (it is also the 13th linspace value) and +1.57 never occurs.
  std::mt19937_64 rng(3);
  std::map<long, int> hist;
  const int n = 5000;
  for (int i = 0; i < n; ++i) {
    const Homography H = sample_homography(100, 100, rng, only(false, false, true, false));
    const Eigen::Vector2d c = map(H, 50, 50), e = map(H, 60, 50);
    EXPECT_NEAR(c.x(), 50, 1e-6);
    const double ang = std::atan2(e.y() - c.y(), e.x() - c.x());  // the point rotation
    hist[std::lround(-ang / (1.57 / 12))]++;
  }
  EXPECT_EQ(hist.count(12), 0u);  // +1.57 excluded
  EXPECT_GT(hist[-12], 0);
  EXPECT_NEAR(hist[0] / double(n), 2.0 / 25, 0.015);
  EXPECT_NEAR(hist[5] / double(n), 1.0 / 25, 0.012);
}

TEST(Homography, ScalingAndPerspectiveAmplitudes) {
  std::mt19937_64 rng(4);
  const int n = 4000;
  int ones = 0;
  double s2 = 0;
  for (int i = 0; i < n; ++i) {
    const Homography H = sample_homography(200, 100, rng, only(false, true, false, false));
    const double s = map(H, 200, 50).x() - map(H, 100, 50).x();  // scale * 100
    if (std::abs(s - 100) < 1e-9) ++ones;
    s2 += (s / 100 - 1) * (s / 100 - 1);
  }
  // 1 of the 5 eligible candidates is scale 1; the others ~ N(1, 0.1).
  EXPECT_NEAR(ones / double(n), 0.2, 0.03);
  EXPECT_NEAR(std::sqrt(s2 / (n - ones)), 0.1, 0.01);
  // Perspective: corner (0.075, 0.075) moves by (hl, pd), each ~ N(0, 0.1) (normalized units).
  double sx = 0, sy = 0;
  for (int i = 0; i < n; ++i) {
    const Homography H = sample_homography(200, 100, rng, only(true, false, false, false));
    const Eigen::Vector2d q = map(H, 0.075 * 200, 0.075 * 100);
    sx += std::pow(q.x() / 200 - 0.075, 2);
    sy += std::pow(q.y() / 100 - 0.075, 2);
  }
  EXPECT_NEAR(std::sqrt(sx / n), 0.1, 0.01);
  EXPECT_NEAR(std::sqrt(sy / n), 0.1, 0.01);
}

TEST(Homography, TranslationKeepsThePatchInside) {
  std::mt19937_64 rng(5);
  for (int i = 0; i < 500; ++i) {
    const Homography H = sample_homography(100, 80, rng, only(false, false, false, true));
    for (auto [x, y] : {std::pair{7.5, 6.0}, {92.5, 74.0}}) {
      const Eigen::Vector2d q = map(H, x, y);
      EXPECT_GE(q.x(), -1e-9);
      EXPECT_LE(q.x(), 100 + 1e-9);
      EXPECT_GE(q.y(), -1e-9);
      EXPECT_LE(q.y(), 80 + 1e-9);
    }
  }
}

TEST(Homography, RejectsBadParameters) {
  std::mt19937_64 rng(1);
  HomographyParams p;
  p.patch_ratio = std::nan("");
  EXPECT_THROW(sample_homography(10, 10, rng, p), dlsd::Error);
  EXPECT_THROW(sample_homography(0, 10, rng), dlsd::Error);
}

TEST(Warp, ImageFollowsTheConvention) {
  // A smooth image; warped(H p) = img(p).
  dlsd::Image<float> img(80, 60);
  for (int y = 0; y < 60; ++y)
    for (int x = 0; x < 80; ++x) img(x, y) = float(100 + 40 * std::sin(x * 0.1) + 30 * std::cos(y * 0.13));
  std::mt19937_64 rng(9);
  const Homography H = sample_homography(80, 60, rng);
  const auto w = warp_image(img.view(), H, 80, 60);
  const Homography Hi = H.inverse();
  int checked = 0;
  for (int y = 5; y < 55; y += 3)
    for (int x = 5; x < 75; x += 3) {
      double sx, sy;
      if (!apply(Hi, x, y, sx, sy) || sx < 2 || sy < 2 || sx > 77 || sy > 57) continue;
      const double expect = 100 + 40 * std::sin(sx * 0.1) + 30 * std::cos(sy * 0.13);
      EXPECT_NEAR(w(x, y), expect, 0.6);
      ++checked;
    }
  EXPECT_GT(checked, 50);
}

TEST(Warp, SegmentsRoundTrip) {
  std::mt19937_64 rng(2);
  const Homography H = sample_homography(640, 480, rng);
  const dlsd::Segments s{{10, 20, 300, 400}, {600, 5, 50, 470}};
  const auto back = warp_segments(warp_segments(s, H), H.inverse());
  ASSERT_EQ(back.size(), 2u);
  for (std::size_t i = 0; i < 2; ++i) {
    EXPECT_NEAR(back[i].x1, s[i].x1, 1e-6);
    EXPECT_NEAR(back[i].y2, s[i].y2, 1e-6);
  }
}

// Distance from (x, y) to s and whether the closest point is well inside the segment.
double seg_dist(const dlsd::Segment& s, double x, double y, bool& interior) {
  const double dx = s.x2 - s.x1, dy = s.y2 - s.y1;
  const double t = ((x - s.x1) * dx + (y - s.y1) * dy) / (dx * dx + dy * dy);
  const double tc = std::clamp(t, 0.0, 1.0), d = std::hypot(s.x1 + tc * dx - x, s.y1 + tc * dy - y);
  // Perpendicular feet are not preserved by a homography: keep a margin from the endpoints.
  const double margin = (2 * d + 2) / std::hypot(dx, dy);
  interior = t > margin && t < 1 - margin;
  return d;
}

TEST(Warp, FieldsMatchRasterizingTheWarpedSegments) {
  // Oracle: rasterize the warped segments directly in the destination frame. Checked where the
  // warp of a DF is well defined to first order: the closest point is inside the segment (not
  // an endpoint, where distances scale radially) and no other segment is within 2 px more
  // (the nearest-segment partition is not preserved by a non-conformal map).
  const int W = 160, H = 120;
  const dlsd::Segments s{{20, 30, 140, 40}, {80, 10, 70, 110}, {30, 100, 130, 60}};
  RasterOptions ro;
  ro.max_dist = 16;
  ro.angle = AngleMode::OffsetNormal;
  const auto src = rasterize(s, W, H, ro);
  std::mt19937_64 rng(11);
  for (int trial = 0; trial < 5; ++trial) {
    const Homography Hm = sample_homography(W, H, rng);
    const auto wf = warp_fields(src.df.view(), src.af.view(), Hm, W, H, 16.0f);
    const auto ws = warp_segments(s, Hm);
    ASSERT_EQ(ws.size(), 3u);
    int n = 0;
    double err = 0, aerr = 0;
    for (int y = 0; y < H; ++y)
      for (int x = 0; x < W; ++x) {
        if (!wf.valid(x, y)) continue;
        double d[3];
        bool in[3];
        for (int k = 0; k < 3; ++k) d[k] = seg_dist(ws[std::size_t(k)], x, y, in[k]);
        const int k = int(std::min_element(d, d + 3) - d);
        bool clear = in[k] && d[k] < 4;
        for (int j = 0; j < 3; ++j) clear &= j == k || d[j] > 2 * d[k] + 2;
        if (!clear) continue;
        // Bilinear interpolation of |d| across the line (the ridge) overestimates by up to half
        // a source pixel, as in the reference; off the ridge the warp is first-order exact.
        double sx, sy;
        ASSERT_TRUE(apply(Hm.inverse(), x, y, sx, sy));
        const int x0 = std::clamp(int(sx), 0, W - 2), y0 = std::clamp(int(sy), 0, H - 2);
        const float m4 =
            std::min({src.df(x0, y0), src.df(x0 + 1, y0), src.df(x0, y0 + 1), src.df(x0 + 1, y0 + 1)});
        const double tol = m4 > 0.75f ? 0.05 + 0.03 * d[k] : 0.7;
        err = std::max(err, std::abs(double(wf.df(x, y)) - d[k]) / tol);
        const double da = std::abs(double(wf.af(x, y)) - angle_mod_pi(ws[std::size_t(k)].angle()));
        aerr = std::max(aerr, std::min(da, kPi - da));
        ++n;
      }
    ASSERT_GT(n, 300);
    EXPECT_LT(err, 1.0) << "trial " << trial;
    EXPECT_LT(aerr, 0.02) << "trial " << trial;
  }
}

TEST(Warp, ValidMaskIsTheNearestWarpOfOnes) {
  std::mt19937_64 rng(12);
  const Homography H = sample_homography(50, 40, rng);
  const auto m = warp_valid_mask(50, 40, H, 50, 40);
  const Homography Hi = H.inverse();
  for (int y = 0; y < 40; ++y)
    for (int x = 0; x < 50; ++x) {
      double sx, sy;
      const bool in = apply(Hi, x, y, sx, sy) && std::nearbyint(sx) >= 0 && std::nearbyint(sx) < 50 &&
                      std::nearbyint(sy) >= 0 && std::nearbyint(sy) < 40;
      EXPECT_EQ(m(x, y), in ? 1 : 0);
    }
}

}  // namespace
