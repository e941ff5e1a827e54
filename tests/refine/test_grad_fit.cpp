// The sub-pixel gradient fit (dlsd/refine/grad_fit.hpp) on images of blurred step edges rendered
// analytically at known sub-pixel lines: it must find the edge at every phase and angle from
// perturbed starts, for both polarities, stay on its own edge beside a stronger one, move a line
// little where the image is noise, keep what it cannot support, and reject bad input.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>

#include "dlsd/error.hpp"
#include "dlsd/refine/grad_fit.hpp"
#include "ref_data.hpp"

namespace dlsd::refine {
namespace {

struct Edge {
  Segment line;
  double contrast;  // grey levels across the edge (sign = polarity)
  double blur;      // Gaussian std of the edge profile, px
};

// I(p) = base + sum contrast * Phi(d(p) / blur) at pixel centres (d = signed distance to the
// edge's line), plus Gaussian noise; rounded to 8 bits.
Image<std::uint8_t> render(const std::vector<Edge>& edges, int w, int h, double noise = 0,
                           std::uint64_t seed = 1) {
  Image<std::uint8_t> img(w, h);
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> n(0, 1);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      double v = 100;
      for (const Edge& e : edges) {
        const Segment& l = e.line;
        const double L = l.length(), nx = -(l.y2 - l.y1) / L, ny = (l.x2 - l.x1) / L;
        const double d = nx * (x - l.x1) + ny * (y - l.y1);
        v += e.contrast * 0.5 * std::erfc(-d / (e.blur * std::sqrt(2.0)));
      }
      if (noise > 0) v += noise * n(rng);
      img(x, y) = std::uint8_t(std::clamp(std::lround(v), 0L, 255L));
    }
  return img;
}

using test::max_end_dist;

Segment line_at(double ang_deg, double cx, double cy, double L) {
  const double a = ang_deg * M_PI / 180;
  return {cx - L / 2 * std::cos(a), cy - L / 2 * std::sin(a), cx + L / 2 * std::cos(a),
          cy + L / 2 * std::sin(a)};
}

using test::perturb;

// Started 0.4 px and 1 degree off, at every phase, angle and polarity, the fit lands within
// 0.03 px of the true edge (8-bit rounding and the discrete gradient are what is left).
TEST(GradFit, FindsABlurredStepEdgeAtEveryPhaseAndAngle) {
  for (double ang : {0.0, 3.0, 12.0, 40.0, 45.0, 50.0, 87.0, 90.0, 135.0})
    for (double phase : {0.0, 0.13, 0.25, 0.5, 0.77})
      for (double contrast : {80.0, -80.0})
        for (double blur : {0.6, 1.2}) {
          const Segment truth = line_at(ang, 50 + phase, 40 + 0.5 * phase, 60);
          const Image<std::uint8_t> img = render({{truth, contrast, blur}}, 100, 80);
          for (double d0 : {-0.4, 0.4}) {
            const Segment start = perturb(truth, d0, d0 > 0 ? 1.0 : -1.0);
            const GradFitResult r = fit_to_image_gradient(img.view(), {start});
            ASSERT_EQ(r.fit[0], 1) << "angle " << ang << " phase " << phase;
            EXPECT_LT(max_end_dist(r.lines[0], truth), 0.03)
                << "angle " << ang << " phase " << phase << " contrast " << contrast << " blur " << blur
                << " d0 " << d0 << " start error " << max_end_dist(start, truth);
            EXPECT_NEAR(r.lines[0].length(), start.length(), 0.05);  // extent kept
          }
        }
}

// A stronger parallel edge beyond the 1.5 px search does not pull the line over. Its gradient
// tail still biases the crossings when it is close: at 4 px (3.3x the contrast) by ~0.22 px
// (measured; documented in grad_fit.hpp), at 6 px by under 0.05 px.
TEST(GradFit, StaysOnItsOwnEdgeBesideAStrongerOne) {
  for (const auto& [gap, tol] : {std::pair{4.0, 0.3}, std::pair{6.0, 0.05}}) {
    const Segment weak = line_at(7, 50.3, 40, 60), strong = line_at(7, 50.3, 40 + gap, 60);
    const Image<std::uint8_t> img = render({{weak, 30, 0.8}, {strong, 100, 0.8}}, 100, 80);
    const GradFitResult r = fit_to_image_gradient(img.view(), {perturb(weak, 0.3, 0.5)});
    ASSERT_EQ(r.fit[0], 1) << "gap " << gap;
    EXPECT_LT(max_end_dist(r.lines[0], weak), tol) << "gap " << gap;
  }
}

// Where the image is noise with no edge, no fit is accepted or, if one is, it stays close: over
// 20 noise images no end moves by more than 0.35 px.
TEST(GradFit, MovesLittleOnPureNoise) {
  const Segment s = line_at(20, 50, 40, 60);
  for (std::uint64_t seed = 1; seed <= 20; ++seed) {
    const Image<std::uint8_t> img = render({}, 100, 80, 20.0, seed);
    EXPECT_LT(max_end_dist(fit_to_image_gradient(img.view(), {s}).lines[0], s), 0.35) << "seed " << seed;
  }
}

// On a noisy but visible edge the fit improves a start 0.4 px off, on average; the fusion with
// the prior moves it less than a data-only fit (huge prior_sigma) does, and more as the noise
// falls (the data's own variance sets its weight).
TEST(GradFit, FusionWeighsTheEdgeByItsNoise) {
  const Segment truth = line_at(30, 50.2, 40.4, 60);
  GradFitOptions loose;
  loose.prior_sigma = 100;
  auto mean_move = [&](double noise, const GradFitOptions& o, double* err) {
    double move = 0, e = 0;
    for (std::uint64_t seed = 1; seed <= 10; ++seed) {
      const Image<std::uint8_t> img = render({{truth, 60, 1.0}}, 100, 80, noise, seed);
      const Segment start = perturb(truth, 0.4, 0.5);
      const Segment r = fit_to_image_gradient(img.view(), {start}, o).lines[0];
      move += max_end_dist(r, start) / 10;
      e += max_end_dist(r, truth) / 10;
    }
    if (err) *err = e;
    return move;
  };
  double err_noisy = 0;
  const double fused_noisy = mean_move(8.0, {}, &err_noisy), loose_noisy = mean_move(8.0, loose, nullptr);
  const double fused_clean = mean_move(1.0, {}, nullptr);
  EXPECT_LT(err_noisy, 0.5 * max_end_dist(perturb(truth, 0.4, 0.5), truth));
  EXPECT_LT(fused_noisy, loose_noisy);
  EXPECT_GT(fused_clean, fused_noisy);
}

TEST(GradFit, KeepsWhatItCannotSupport) {
  Image<std::uint8_t> flat(100, 80);
  for (auto& v : flat.vec()) v = 90;
  const Segment s = line_at(10, 50, 40, 60), tiny = line_at(10, 50, 40, 5);
  const GradFitResult r = fit_to_image_gradient(flat.view(), {s});
  EXPECT_EQ(r.fit[0], 0);
  EXPECT_EQ(r.lines[0].x1, s.x1);
  EXPECT_EQ(r.lines[0].y2, s.y2);
  // Too short for crossings beyond the end margins, or lying outside the image.
  const Image<std::uint8_t> img = render({{s, 80, 1.0}}, 100, 80);
  const Segment outside{300, 300, 360, 310}, huge{1e12, 5, 2e12, 9};
  const GradFitResult q = fit_to_image_gradient(img.view(), {tiny, outside, huge});
  EXPECT_EQ(q.fit[0], 0);
  EXPECT_EQ(q.fit[1], 0);
  EXPECT_EQ(q.fit[2], 0);
  EXPECT_EQ(q.lines[1].x1, 300);
  // An edge 5 px away is out of reach (search 1.5 px): kept.
  EXPECT_EQ(fit_to_image_gradient(img.view(), {perturb(s, 5.0, 0)}).fit[0], 0);
}

TEST(GradFit, GradientOfARampIsItsSlope) {
  Image<std::uint8_t> ramp(40, 30);
  for (int y = 0; y < 30; ++y)
    for (int x = 0; x < 40; ++x) ramp(x, y) = std::uint8_t(3 * x + 2 * y);
  const ImageGradient g = smoothed_gradient(ramp.view(), 0.7);
  for (int y = 5; y < 25; ++y)
    for (int x = 5; x < 35; ++x) {
      EXPECT_NEAR(g.gx(x, y), 3.0f, 1e-4);
      EXPECT_NEAR(g.gy(x, y), 2.0f, 1e-4);
    }
}

TEST(GradFit, RejectsBadInput) {
  const Image<std::uint8_t> img = render({{line_at(0, 50, 40, 60), 80, 1.0}}, 100, 80);
  const double nan = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(fit_to_image_gradient(img.view(), {{nan, 1, 2, 3}}), Error);
  for (auto bad :
       {+[](GradFitOptions& o) { o.sigma = -1; }, +[](GradFitOptions& o) { o.search = 0.1; },
        +[](GradFitOptions& o) { o.prior_sigma = 0; }, +[](GradFitOptions& o) { o.iterations = 0; },
        +[](GradFitOptions& o) { o.min_crossings = 1; },
        +[](GradFitOptions& o) { o.huber = std::numeric_limits<double>::quiet_NaN(); }}) {
    GradFitOptions o;
    bad(o);
    EXPECT_THROW(fit_to_image_gradient(img.view(), {line_at(0, 50, 40, 60)}, o), Error);
  }
  EXPECT_THROW(smoothed_gradient(ImageView<const std::uint8_t>{}, 1.0), Error);
  EXPECT_THROW(fit_to_image_gradient(ImageGradient{}, {line_at(0, 50, 40, 60)}), Error);
}

}  // namespace
}  // namespace dlsd::refine
