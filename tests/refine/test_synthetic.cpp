// Refinement on fields rasterized from known segments (dlsd/gt/rasterize.hpp): convergence,
// zero residual at the truth, analytic derivatives vs finite differences, borders, threads.
#include <ceres/gradient_checker.h>
#include <gtest/gtest.h>

#include <random>

#include "dlsd/error.hpp"
#include "dlsd/gt/rasterize.hpp"
#include "dlsd/refine/costs.hpp"
#include "dlsd/refine/refine.hpp"
#include "ref_data.hpp"

namespace dlsd::refine {
namespace {

// Like refine-reference: exact distances capped at 5 (the network's range), AF of the nearest
// segment everywhere.
gt::Raster raster(const Segments& s, int w, int h) {
  gt::Raster r = gt::rasterize(s, w, h, {});
  for (float& v : r.df.vec()) v = std::min(v, 5.0f);
  return r;
}

using test::perturb;

double max_endpoint_dist_to_line(const Segment& a, const Segment& truth) {
  return 2 * test::perp_dist(a, truth) - std::min(test::perp_dist({a.x1, a.y1, a.x1, a.y1}, truth),
                                                  test::perp_dist({a.x2, a.y2, a.x2, a.y2}, truth));
}

Segments random_segments(int n, int w, int h, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> ux(30, w - 30), uy(30, h - 30), ul(30, 90), ua(-M_PI, M_PI);
  Segments s;
  for (int attempt = 0; attempt < 100000 && int(s.size()) < n; ++attempt) {  // bounded: never hangs
    const double mx = ux(rng), my = uy(rng), L = ul(rng), a = ua(rng);
    const Segment c{mx - 0.5 * L * std::cos(a), my - 0.5 * L * std::sin(a), mx + 0.5 * L * std::cos(a),
                    my + 0.5 * L * std::sin(a)};
    bool clear = true;  // keep segments apart so that each one's DF valley is its own
    for (const Segment& o : s)
      if (std::hypot(o.mid().x - c.mid().x, o.mid().y - c.mid().y) < 0.5 * (o.length() + L) + 12)
        clear = false;
    if (clear) s.push_back(c);
  }
  return s;
}

// Perturbations of 1-2 px and 1-3 degrees (the check) need a basin wider than the
// reference's: it flattens DF > 1.1 to 2, so a segment whose far end starts > ~1.5 px away sees
// no slope there. With df_flat_above = 5 (the DF cap: no flattening) every segment returns;
// with the reference's 1.1, perturbations within its basin (0.5-1 px, 0.5-1 degree) do.
void check_convergence(double dmin, double dmax, double amin, double amax, double flat_above) {
  const int w = 320, h = 240;
  const Segments truth = random_segments(12, w, h, 1);
  const gt::Raster r = raster(truth, w, h);
  std::mt19937_64 rng(2);
  std::uniform_real_distribution<double> ud(dmin, dmax), ua(amin, amax);
  std::bernoulli_distribution sign;
  Segments in;
  for (const Segment& t : truth)
    in.push_back(perturb(t, (sign(rng) ? 1 : -1) * ud(rng), (sign(rng) ? 1 : -1) * ua(rng)));
  for (bool df4 : {false, true}) {
    Options o = df4 ? Options::deeplsd_optimize() : Options::line_refiner();
    o.use_vps = false;
    o.df_flat_above = flat_above;
    const Result res = refine(r.df.view(), r.af.view(), in, o);
    // The fixed point of the truth itself: bicubic interpolation of a V-shaped DF sampled at
    // pixel centres biases the minimum by up to ~0.2 px depending on the sub-pixel position (the
    // reference shows the same: max 0.17 px on synthetic-manhattan). Convergence is measured
    // against that fixed point, accuracy against the truth.
    const Result fix = refine(r.df.view(), r.af.view(), truth, o);
    ASSERT_EQ(res.lines.size(), truth.size());
    double worst = 0, mean = 0;
    for (std::size_t i = 0; i < truth.size(); ++i) {
      EXPECT_GT(max_endpoint_dist_to_line(in[i], truth[i]), 0.9 * dmin) << i;
      EXPECT_LT(max_endpoint_dist_to_line(res.lines[i], fix.lines[i]), 0.1)
          << "segment " << i << " df4 " << df4;
      EXPECT_LT(test::perp_dist(res.lines[i], truth[i]), 0.25) << "segment " << i << " df4 " << df4;
      mean += test::perp_dist(res.lines[i], truth[i]) / double(truth.size());
      worst = std::max(worst, max_endpoint_dist_to_line(res.lines[i], fix.lines[i]));
      EXPECT_NEAR(res.lines[i].length(), truth[i].length(), 1e-9);  // length is fixed
      // Endpoint order of the input is kept.
      EXPECT_GT((res.lines[i].x2 - res.lines[i].x1) * (in[i].x2 - in[i].x1) +
                    (res.lines[i].y2 - res.lines[i].y1) * (in[i].y2 - in[i].y1),
                0);
    }
    EXPECT_LT(mean, 0.1);
    std::printf(
        "flat_above %.2g df4 %d: worst endpoint distance to the fixed point %.4f px, mean distance to the "
        "truth %.4f px\n",
        flat_above, int(df4), worst, mean);
  }
}

TEST(RefineSynthetic, PerturbedSegmentsConvergeWithinATenthOfAPixel) {
  check_convergence(1.0, 2.0, 1.0, 3.0, 5.0);
}

TEST(RefineSynthetic, ReferenceBasinConverges) {
  check_convergence(0.5, 1.0, 0.5, 1.0, 1.1);
}

TEST(RefineSynthetic, ZeroResidualAndFixedPointAtTheTruth) {
  // Axis-aligned segment on integer coordinates: every sample lies on grid rows where DF = 0.
  const Segments truth{{40, 50, 120, 50}};
  const gt::Raster r = raster(truth, 160, 100);
  const Fields f(r.df.view(), r.af.view(), false, 1.1, 2.0);
  LineCost cost(f, 80, 50, 80, 1, 1, 0.2, nullptr);
  double x[2] = {0, 0};
  const double* p[] = {x};
  std::vector<double> res(std::size_t(cost.num_residuals()));
  ASSERT_TRUE(cost.Evaluate(p, res.data(), nullptr));
  for (double v : res) EXPECT_NEAR(v, 0, 1e-12);
  // Refining the truth leaves it where it is.
  Options o;
  o.use_vps = false;
  const Result out = refine(r.df.view(), r.af.view(), truth, o);
  EXPECT_LT(test::seg_diff(out.lines[0], truth[0]), 1e-6);
}

TEST(RefineSynthetic, GradientCheckerOnEveryCost) {
  const Segments truth = random_segments(3, 200, 150, 4);
  const gt::Raster r = raster(truth, 200, 150);
  // The angle field is read by nearest neighbour, piecewise constant in position: a finite
  // difference that crosses a pixel boundary jumps. A constant AF makes the read exactly
  // constant, so the check covers the theta derivative of the angle residual; the DF part uses
  // the rasterized field (bicubic, C1).
  const Image<float> af(200, 150, 0.7f);
  const Fields f(r.df.view(), af.view(), false, 5.0, 2.0);
  const Vp vp{900, -400, 1}, vp_inf{0.6, 0.8, 0};
  // GradientChecker differentiates with Ridders' method, whose default initial step (1 % of the
  // parameter, ~1 px at a segment end) spans several bicubic cells and returns garbage there;
  // a small initial step keeps the extrapolation inside the smooth pieces.
  ceres::NumericDiffOptions nd;
  nd.ridders_relative_initial_step_size = 1e-5;
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> ud(-1.5, 1.5), ua(-0.05, 0.05);
  for (const Segment& t : truth)
    for (const Vp* v : {static_cast<const Vp*>(nullptr), &vp, &vp_inf}) {
      const Point2 m = t.mid();
      // DF-only, DF + angle and DF + angle + VP variants.
      for (double lambda_angle : {0.0, 1.0}) {
        LineCost cost(f, m.x, m.y, t.length(), 1.0, lambda_angle, 0.2, v);
        ceres::GradientChecker gc(&cost, static_cast<const std::vector<const ceres::Manifold*>*>(nullptr),
                                  nd);
        for (int k = 0; k < 5; ++k) {
          double x[2] = {ud(rng), t.angle() + ua(rng)};
          const double* p[] = {x};
          ceres::GradientChecker::ProbeResults pr;
          EXPECT_TRUE(gc.Probe(p, 1e-4, &pr)) << pr.error_log;  // C1 spline: FD noise ~1e-5
        }
      }
    }
  // The VP refit residual (ambient 3-vector; refine() puts it on ceres::SphereManifold<3>).
  ceres::AutoDiffCostFunction<VpResidual, 1, 3> vc(new VpResidual{10, 20, 40, 35});
  ceres::GradientChecker gc(&vc, static_cast<const std::vector<const ceres::Manifold*>*>(nullptr), nd);
  for (const Vp& v : {Vp{0.9, -0.4, 0.001}, Vp{0.6, 0.8, 0.0}}) {
    double x[3] = {v[0], v[1], v[2]};
    const double n = std::sqrt(x[0] * x[0] + x[1] * x[1] + x[2] * x[2]);
    for (double& c : x) c /= n;
    const double* p[] = {x};
    ceres::GradientChecker::ProbeResults pr;
    EXPECT_TRUE(gc.Probe(p, 1e-6, &pr)) << pr.error_log;
  }
}

TEST(RefineSynthetic, BicubicEqualsCeresInterpolator) {
  const gt::Raster r = raster({{10, 12, 70, 40}, {20, 60, 80, 55}}, 90, 70);
  const Fields f(r.df.view(), r.af.view(), false, 1.1, 2.0);
  const ceres::Grid2D<double, 1> grid = f.padded_grid();
  const ceres::BiCubicInterpolator<ceres::Grid2D<double, 1>> ref(grid);
  std::mt19937_64 rng(8);
  std::uniform_real_distribution<double> ux(-10, 100), uy(-10, 80);
  for (int i = 0; i < 2000; ++i) {
    const double x = i < 10 ? double(i * 9) : ux(rng), y = i < 10 ? double(i * 7) : uy(rng);
    double v, dx, dy, rv, rdx, rdy;
    f.df(x, y, &v, &dx, &dy);
    ref.Evaluate(y, x, &rv, &rdy, &rdx);
    ASSERT_EQ(v, rv) << x << " " << y;
    ASSERT_EQ(dx, rdx) << x << " " << y;
    ASSERT_EQ(dy, rdy) << x << " " << y;
  }
}

TEST(RefineSynthetic, SamplesOutsideTheImageAreHandled) {
  const Segments truth{{-20, 30, 60, 30}, {150, 10, 230, 90}, {10, 140, 90, 160}};
  const gt::Raster r = raster(truth, 200, 150);
  Segments in = truth;
  in.push_back({-50, -50, -10, -20});  // entirely outside
  in.push_back({std::nextafter(0.0, 1.0), 149.5, 199.5, 0.0});
  in.push_back({1e15, -1e15, 1e15 + 30, -1e15});  // absurdly far
  in.push_back({60, 70, 60, 70});                 // zero length
  Options o;
  o.use_vps = false;
  const Result res = refine(r.df.view(), r.af.view(), in, o);
  for (const Segment& s : res.lines) {
    EXPECT_TRUE(std::isfinite(s.x1) && std::isfinite(s.y1) && std::isfinite(s.x2) && std::isfinite(s.y2));
  }
  // The part inside still pins the first segment near its true row.
  EXPECT_LT(std::abs(res.lines[0].mid().y - 30), 0.5);
  const Fields f(r.df.view(), r.af.view(), false, 1.1, 2.0);
  double v, dx, dy;
  f.df(-100, -100, &v, &dx, &dy);  // beyond the padding: the outer ring value, flat
  EXPECT_EQ(v, 10);
  EXPECT_EQ(dx, 0);
  f.df(std::nan(""), 1e300, &v, &dx, &dy);  // no undefined int conversion inside the interpolator
  EXPECT_EQ(v, 10);
  double c, s;
  f.angle(std::nan(""), 1e9, &c, &s);  // clamped, no out-of-bounds read
  EXPECT_TRUE(std::isfinite(c) && std::isfinite(s));
}

TEST(RefineSynthetic, ResultIndependentOfThreadCountAndVpsHelp) {
  const int w = 640, h = 480;
  // Manhattan scene: segments towards 3 VPs, perturbed.
  const std::vector<Vp> vps{{-401.59, 169.23, 1}, {319.5, 3797.18, 1}, {673.04, 169.23, 1}};
  std::mt19937_64 rng(9);
  std::uniform_real_distribution<double> ux(30, w - 30), uy(30, h - 30), ul(30, 100), ud(-1.5, 1.5),
      ua(-2, 2);
  Segments truth, in;
  for (int attempt = 0; attempt < 20000 && truth.size() < 90; ++attempt) {
    const Vp& v = vps[truth.size() % 3];
    const double mx = ux(rng), my = uy(rng), L = ul(rng);
    const double dx = v[0] - mx, dy = v[1] - my, n = std::hypot(dx, dy);
    const Segment c{mx - 0.5 * L * dx / n, my - 0.5 * L * dy / n, mx + 0.5 * L * dx / n,
                    my + 0.5 * L * dy / n};
    bool clear = true;
    for (const Segment& o : truth)
      if (std::hypot(o.mid().x - mx, o.mid().y - my) < 0.5 * (o.length() + L) + 6) clear = false;
    if (clear) truth.push_back(c), in.push_back(perturb(c, ud(rng), ua(rng)));
  }
  ASSERT_GE(truth.size(), 45u);
  const gt::Raster r = raster(truth, w, h);
  Options o;
  o.num_threads = 1;
  const Result a = refine(r.df.view(), r.af.view(), in, o);
  o.num_threads = 2;
  const Result b = refine(r.df.view(), r.af.view(), in, o);
  ASSERT_EQ(a.lines.size(), b.lines.size());
  for (std::size_t i = 0; i < a.lines.size(); ++i) EXPECT_EQ(test::seg_diff(a.lines[i], b.lines[i]), 0.0);
  EXPECT_EQ(a.assignment, b.assignment);
  EXPECT_EQ(a.vps.size(), 3u);
  o.use_vps = false;
  const Result c = refine(r.df.view(), r.af.view(), in, o);
  double with = 0, without = 0;
  for (std::size_t i = 0; i < truth.size(); ++i) {
    with += test::perp_dist(a.lines[i], truth[i]) / double(truth.size());
    without += test::perp_dist(c.lines[i], truth[i]) / double(truth.size());
  }
  std::printf("mean perpendicular distance: with VPs %.4f px, without %.4f px\n", with, without);
  EXPECT_LT(with, 0.05);
  EXPECT_LT(without, 0.05);
}

TEST(RefineSynthetic, RejectsBadInput) {
  const gt::Raster r = raster({{10, 10, 50, 10}}, 64, 32);
  const gt::Raster other = raster({{10, 10, 50, 10}}, 32, 32);
  Options o;
  EXPECT_THROW(refine(r.df.view(), other.af.view(), {{1, 1, 5, 5}}, o), Error);
  EXPECT_THROW(refine(r.df.view(), r.af.view(), {{1, std::nan(""), 5, 5}}, o), Error);
  o.lambda_vp = -1;
  EXPECT_THROW(refine(r.df.view(), r.af.view(), {{1, 1, 5, 5}}, o), Error);
  o = {};
  o.vp_threshold = 0;
  EXPECT_THROW(refine(r.df.view(), r.af.view(), {{1, 1, 5, 5}}, o), Error);
  Image<float> bad = r.df;
  bad(3, 3) = std::nanf("");
  EXPECT_THROW(refine(bad.view(), r.af.view(), {{1, 1, 5, 5}}, Options{}), Error);
  Initial init;
  init.orientations = {0.0, 1.0};  // wrong count
  EXPECT_THROW(refine(r.df.view(), r.af.view(), {{1, 1, 5, 5}}, Options{}, init), Error);
  EXPECT_TRUE(refine(r.df.view(), r.af.view(), {}, Options{}).lines.empty());
}

}  // namespace
}  // namespace dlsd::refine
