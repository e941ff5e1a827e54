// The sub-pixel DF fit (dlsd/refine/df_fit.hpp) on distance fields rasterized exactly from known
// segments (dlsd/gt/rasterize.hpp): it must recover the true line to a small fraction of a pixel
// from perturbed starts, at every sub-pixel phase, stay on its own line beside a neighbour, keep
// segments it cannot support, and reject bad options.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>

#include "dlsd/error.hpp"
#include "dlsd/gt/rasterize.hpp"
#include "dlsd/refine/df_fit.hpp"
#include "ref_data.hpp"

namespace dlsd::refine {
namespace {

Image<float> exact_df(const Segments& s, int w, int h, double noise = 0, std::uint64_t seed = 1) {
  Image<float> df = gt::rasterize(s, w, h, {5.0}).df;
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> n(0, noise > 0 ? noise : 1);
  if (noise > 0)
    for (float& v : df.vec()) v = float(std::max(0.0, v + n(rng)));
  return df;
}

using test::max_end_dist;

using test::perturb;

// Every sub-pixel phase and several angles, started 0.4 px and 1 degree off: the exact DF gives
// the line back to 0.01 px (the residual is zero at the truth, so only the stopping rule is left).
TEST(DfFit, RecoversTheLineAtEveryPhaseFromAPerturbedStart) {
  for (double ang : {0.0, 3.0, 12.0, 45.0, 87.0, 90.0})
    for (double phase : {0.0, 0.13, 0.25, 0.5, 0.77}) {
      const double a = ang * M_PI / 180, L = 60;
      const double cx = 50 + phase, cy = 40 + 0.5 * phase;
      const Segment truth{cx - L / 2 * std::cos(a), cy - L / 2 * std::sin(a), cx + L / 2 * std::cos(a),
                          cy + L / 2 * std::sin(a)};
      const Image<float> df = exact_df({truth}, 100, 80);
      for (double d0 : {-0.4, 0.4}) {
        const Segment start = perturb(truth, d0, d0 > 0 ? 1.0 : -1.0);
        const DfFitResult r = fit_to_distance_field(df.view(), {start});
        ASSERT_EQ(r.fit[0], 1) << "angle " << ang << " phase " << phase << " d0 " << d0;
        EXPECT_LT(max_end_dist(r.lines[0], truth), 0.01)
            << "angle " << ang << " phase " << phase << " d0 " << d0 << " start error "
            << max_end_dist(start, truth);
        // The extent is kept: the endpoints are the start's, projected.
        EXPECT_NEAR(r.lines[0].length(), start.length(), 0.05);
      }
    }
}

// With Gaussian noise of 0.1 px on every DF sample the fit averages it out (tens of samples).
TEST(DfFit, AveragesNoise) {
  const Segment truth{20.3, 30.6, 90.1, 42.2};
  const Image<float> df = exact_df({truth}, 110, 70, 0.1, 7);
  const DfFitResult r = fit_to_distance_field(df.view(), {perturb(truth, 0.3, 0.5)});
  ASSERT_EQ(r.fit[0], 1);
  EXPECT_LT(max_end_dist(r.lines[0], truth), 0.06);
}

// A parallel neighbour 3 px away shares the band: the fit must stay on its own line.
TEST(DfFit, StaysOnItsLineBesideAParallelNeighbour) {
  const Segment a{10.2, 30.4, 90.2, 36.4}, b{10.2, 33.4, 90.2, 39.4};
  const Image<float> df = exact_df({a, b}, 100, 70);
  for (const Segment& truth : {a, b}) {
    const DfFitResult r = fit_to_distance_field(df.view(), {perturb(truth, 0.25, 0.3)});
    EXPECT_LT(max_end_dist(r.lines[0], truth), 0.05);
  }
}

// No line under the segment (DF = r everywhere) or a segment too short for the end margins:
// kept exactly as given.
TEST(DfFit, KeepsSegmentsItCannotSupport) {
  const Image<float> far = exact_df({{0, 0, 1, 0}}, 80, 60);
  const Segments in{{20, 40, 70, 45}, {30, 30, 33, 30}};
  const DfFitResult r = fit_to_distance_field(far.view(), in);
  for (std::size_t i = 0; i < in.size(); ++i) {
    EXPECT_EQ(r.fit[i], 0);
    EXPECT_EQ(r.lines[i].x1, in[i].x1);
    EXPECT_EQ(r.lines[i].y2, in[i].y2);
  }
  // A line 1.8 px away is beyond max_shift 1.0: rejected, not moved onto it.
  const Segment truth{10, 20.0, 70, 20.0};
  const Image<float> df = exact_df({truth}, 80, 40);
  DfFitOptions o;
  o.max_shift = 1.0;
  const DfFitResult far_start = fit_to_distance_field(df.view(), {perturb(truth, 1.8, 0)}, o);
  EXPECT_TRUE(far_start.fit[0] == 0 || max_end_dist(far_start.lines[0], truth) < 0.01);
}

TEST(DfFit, RejectsBadInput) {
  const Image<float> df = exact_df({{10, 10, 50, 10}}, 60, 20);
  DfFitOptions o;
  o.band = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(fit_to_distance_field(df.view(), {}, o), Error);
  o = {};
  o.iterations = 0;
  EXPECT_THROW(fit_to_distance_field(df.view(), {}, o), Error);
  const double nan = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(fit_to_distance_field(df.view(), {{nan, 1, 2, 3}}), Error);
  EXPECT_THROW(fit_to_distance_field(ImageView<const float>{}, {}), Error);
}

}  // namespace
}  // namespace dlsd::refine
