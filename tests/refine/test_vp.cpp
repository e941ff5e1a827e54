// VP detection on synthetic scenes with known VPs.
#include <gtest/gtest.h>

#include <random>

#include "dlsd/error.hpp"
#include "dlsd/refine/vp.hpp"
#include "ref_data.hpp"

namespace dlsd::refine {
namespace {

constexpr double kF = 500, kPx = 319.5, kPy = 239.5;

// A camera rotated by yaw/pitch looking at a Manhattan world: VP_i = K R e_i.
std::vector<Vp> manhattan_vps(double yaw_deg, double pitch_deg) {
  const double a = yaw_deg * M_PI / 180, b = pitch_deg * M_PI / 180;
  const double Ry[3][3] = {{std::cos(a), 0, std::sin(a)}, {0, 1, 0}, {-std::sin(a), 0, std::cos(a)}};
  const double Rx[3][3] = {{1, 0, 0}, {0, std::cos(b), -std::sin(b)}, {0, std::sin(b), std::cos(b)}};
  std::vector<Vp> out;
  for (int i = 0; i < 3; ++i) {
    double d[3];
    for (int r = 0; r < 3; ++r) {
      d[r] = 0;
      for (int k = 0; k < 3; ++k) d[r] += Rx[r][k] * Ry[k][i];
    }
    out.push_back({kF * d[0] + kPx * d[2], kF * d[1] + kPy * d[2], d[2]});
  }
  return out;
}

// counts[k] segments of 30-120 px towards VP k, midpoints uniform in the image, endpoints
// jittered by `noise` px, plus `clutter` random segments.
Segments scene(const std::vector<Vp>& vps, const std::vector<int>& counts, double noise, int clutter,
               std::uint64_t seed, std::vector<int>* truth) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> ux(20, 620), uy(20, 460), ul(30, 120), ua(0, 2 * M_PI);
  std::normal_distribution<double> nz(0, noise);
  Segments s;
  for (std::size_t k = 0; k < vps.size(); ++k)
    for (int i = 0; i < counts[k]; ++i) {
      const double mx = ux(rng), my = uy(rng), L = ul(rng);
      double dx = vps[k][0] - mx * vps[k][2], dy = vps[k][1] - my * vps[k][2];
      const double nn = std::hypot(dx, dy);
      dx /= nn, dy /= nn;
      s.push_back({mx - 0.5 * L * dx + nz(rng), my - 0.5 * L * dy + nz(rng), mx + 0.5 * L * dx + nz(rng),
                   my + 0.5 * L * dy + nz(rng)});
      truth->push_back(int(k));
    }
  for (int i = 0; i < clutter; ++i) {
    const double mx = ux(rng), my = uy(rng), L = ul(rng), a = ua(rng);
    s.push_back({mx - 0.5 * L * std::cos(a), my - 0.5 * L * std::sin(a), mx + 0.5 * L * std::cos(a),
                 my + 0.5 * L * std::sin(a)});
    truth->push_back(-1);
  }
  return s;
}

// n segments per VP.
Segments scene(const std::vector<Vp>& vps, int n, double noise, int clutter, std::uint64_t seed,
               std::vector<int>* truth) {
  return scene(vps, std::vector<int>(vps.size(), n), noise, clutter, seed, truth);
}

double best_match_deg(const Vp& truth, const std::vector<Vp>& found) {
  double best = 180;
  for (const Vp& v : found) best = std::min(best, test::vp_angle_deg(truth, v, kF, kPx, kPy));
  return best;
}

TEST(VpResidual, ZeroOnLinesThroughTheVpAndHalfLengthSineOtherwise) {
  const Segment s{10, 10, 30, 10};                       // horizontal, midpoint (20, 10)
  EXPECT_NEAR(vp_residual(s, {1000, 10, 1}), 0, 1e-12);  // finite, on the line
  EXPECT_NEAR(vp_residual(s, {1, 0, 0}), 0, 1e-12);      // at infinity along the segment
  EXPECT_NEAR(vp_residual(s, {0, 1, 0}), 10, 1e-12);     // perpendicular: half the length
  EXPECT_NEAR(vp_residual(s, {20 + 100, 10 + 100, 1}), 10 * std::sin(M_PI / 4), 1e-12);
  EXPECT_NEAR(vp_residual({30, 10, 10, 10}, {120, 110, 1}), 10 * std::sin(M_PI / 4), 1e-12);  // symmetric
}

TEST(VpDetection, ThreeVpSceneWithinHalfADegree) {
  const std::vector<Vp> truth = manhattan_vps(35, 8);
  std::vector<int> lab;
  const Segments s = scene(truth, 50, 0.3, 40, 7, &lab);
  const VpResult r = detect_vps(s, {});
  ASSERT_EQ(r.assignment.size(), s.size());
  EXPECT_EQ(r.vps.size(), 3u);
  for (const Vp& t : truth) EXPECT_LT(best_match_deg(t, r.vps), 0.5);
  // Most true members are assigned, and to a VP that is the right one.
  int ok = 0;
  for (std::size_t i = 0; i < s.size(); ++i)
    if (lab[i] >= 0 && r.assignment[i] >= 0)
      ok += test::vp_angle_deg(truth[std::size_t(lab[i])], r.vps[std::size_t(r.assignment[i])], kF, kPx,
                               kPy) < 1;
  EXPECT_GT(ok, 130);
}

TEST(VpDetection, VpAtInfinity) {
  // Camera looking straight along z with yaw 0: the x and y directions vanish at infinity.
  const std::vector<Vp> truth = manhattan_vps(0, 0);
  std::vector<int> lab;
  const Segments s = scene(truth, 40, 0.2, 0, 3, &lab);
  const VpResult r = detect_vps(s, {});
  EXPECT_EQ(r.vps.size(), 3u);
  for (const Vp& t : truth) EXPECT_LT(best_match_deg(t, r.vps), 0.5);
  int at_inf = 0;
  for (const Vp& v : r.vps) at_inf += std::abs(v[2]) < 1e-3;
  EXPECT_EQ(at_inf, 2);
}

// A dominant family with 1 px endpoint noise: after the two strong VPs, the best proposal is a
// "halo" of the dominant VP (a VP slightly off it that fits part of its members better). The
// model competition (Progressive-X's label-cost energy) keeps it, so the compound model changes
// and later proposals reach the weak VP; the earlier merge rule folded the halo back and it was
// proposed again in every round: that search found the 12-segment VP in none of these 10 scenes
// (2.0 VPs per scene), this one finds it in 7, with the merge after the search and without it
// (`deeplsd eval`'s settings: 1.5 px, support 2).
TEST(VpDetection, AHaloOfTheDominantVpDoesNotStallTheSearch) {
  VpOptions o;
  o.threshold = 1.5;
  o.min_support = 2;
  VpOptions raw = o;
  raw.merge_duplicates = false;
  int found = 0, found_raw = 0;
  std::size_t vps = 0, vps_raw = 0;
  for (std::uint64_t seed = 0; seed < 10; ++seed) {
    const std::vector<Vp> truth = manhattan_vps(10 + 4.0 * double(seed), -15 + 3.0 * double(seed));
    std::vector<int> lab;
    const Segments s = scene(truth, {300, 80, 12}, 1.0, 60, 100 + seed, &lab);
    const VpResult r = detect_vps(s, o), rr = detect_vps(s, raw);
    found += best_match_deg(truth[2], r.vps) < 1;
    found_raw += best_match_deg(truth[2], rr.vps) < 1;
    vps += r.vps.size(), vps_raw += rr.vps.size();
    for (int k : {0, 1}) EXPECT_LT(best_match_deg(truth[std::size_t(k)], r.vps), 2.5) << "scene " << seed;
  }
  EXPECT_GE(found, 5);
  EXPECT_GE(found_raw, 5);
  // The merge after the search removes the halos (these scenes: 44 VPs against 75).
  EXPECT_LT(double(vps), 0.75 * double(vps_raw));
}

// length_weight only changes the weights (L / L_max)^e: with segments of one length (up to
// rounding) every weight is 1 for any e, so the search finds the same VPs; with lengths of
// 30-120 px the weights differ and so does the result.
TEST(VpDetection, LengthWeightChangesOnlyTheWeights) {
  const std::vector<Vp> truth = manhattan_vps(25, 5);
  Segments same;
  for (int k = 0; k < 3; ++k)
    for (int i = 0; i < 30; ++i) {
      const double mx = 40 + 19.0 * i, my = 40 + 13.0 * ((7 * i + 11 * k) % 30);
      double dx = truth[std::size_t(k)][0] - mx * truth[std::size_t(k)][2];
      double dy = truth[std::size_t(k)][1] - my * truth[std::size_t(k)][2];
      const double n = std::hypot(dx, dy);
      dx *= 25 / n, dy *= 25 / n;
      const double ox = 0.3 * std::sin(i), oy = 0.3 * std::cos(i);  // off the VP by a shift
      same.push_back({mx - dx + ox, my - dy + oy, mx + dx + ox, my + dy + oy});
    }
  VpOptions uniform;
  uniform.length_weight = 0;
  const VpResult a = detect_vps(same, {}), b = detect_vps(same, uniform);
  ASSERT_EQ(a.vps.size(), b.vps.size());
  for (std::size_t k = 0; k < a.vps.size(); ++k)
    for (int c = 0; c < 3; ++c) EXPECT_NEAR(a.vps[k][std::size_t(c)], b.vps[k][std::size_t(c)], 1e-9);
  EXPECT_EQ(a.vps.size(), 3u);
  std::vector<int> lab;
  const Segments mixed = scene(truth, 40, 0.5, 20, 9, &lab);
  const VpResult c = detect_vps(mixed, {}), d = detect_vps(mixed, uniform);
  EXPECT_TRUE(c.vps.size() != d.vps.size() || c.vps != d.vps);
  for (const Vp& t : truth) EXPECT_LT(best_match_deg(t, d.vps), 1.0);
}

TEST(VpDetection, DeterministicForASeedAndEmptyOnClutter) {
  std::vector<int> lab;
  const Segments s = scene(manhattan_vps(20, -5), 30, 0.3, 30, 11, &lab);
  VpOptions o;
  o.seed = 5;
  const VpResult a = detect_vps(s, o), b = detect_vps(s, o);
  ASSERT_EQ(a.vps.size(), b.vps.size());
  for (std::size_t k = 0; k < a.vps.size(); ++k)
    for (int c = 0; c < 3; ++c) EXPECT_NEAR(a.vps[k][std::size_t(c)], b.vps[k][std::size_t(c)], 1e-9);
  EXPECT_EQ(a.vps.size(), 3u);
  EXPECT_EQ(a.assignment, b.assignment);
  lab.clear();
  const Segments c = scene({}, 0, 0, 60, 2, &lab);  // random directions only
  EXPECT_LE(detect_vps(c, {}).vps.size(), 1u);
  EXPECT_TRUE(detect_vps({}, {}).vps.empty());
}

TEST(VpFit, LengthWeightedFitRecoversExactVp) {
  const Vp v{400, -300, 1};
  Segments s;
  for (int i = 0; i < 5; ++i) {
    const double mx = 50 + 40 * i, my = 200 + 10 * i * i;
    const double dx = v[0] - mx, dy = v[1] - my, n = std::hypot(dx, dy);
    s.push_back({mx - 20 * dx / n, my - 20 * dy / n, mx + 20 * dx / n, my + 20 * dy / n});
  }
  const Vp f = fit_vp(s, {0, 1, 2, 3, 4});
  EXPECT_NEAR(f[0] / f[2], 400, 1e-6);
  EXPECT_NEAR(f[1] / f[2], -300, 1e-6);
  EXPECT_THROW(fit_vp(s, {0}), Error);
}

// The angle cap (VpOptions::max_angle_deg): a 20 px segment 4 deg off a VP has d_VP = 0.7 px, an
// inlier under 1.5 px; with a 1 deg cap it counts as 1.5 / sin(1 deg) * sin(4 deg) = 6 px and is
// left out. The exact long segments that make the VP stay its members.
TEST(VpDetection, AngleCapLeavesShortSegmentsFarOffTheVpOut) {
  const Vp v{1000, 240, 1};
  std::vector<int> lab;
  Segments s = scene({v}, 20, 0.0, 0, 3, &lab);
  const std::size_t n_exact = s.size();
  for (int i = 0; i < 5; ++i) {
    const double mx = 100 + 60 * i, my = 100 + 50 * i;
    const double a = std::atan2(v[1] - my, v[0] - mx) + 4 * M_PI / 180;
    s.push_back({mx - 10 * std::cos(a), my - 10 * std::sin(a), mx + 10 * std::cos(a), my + 10 * std::sin(a)});
  }
  VpOptions o;
  o.threshold = 1.5;
  o.min_support = 2;
  for (const double cap : {0.0, 1.0}) {
    o.max_angle_deg = cap;
    const VpResult r = detect_vps(s, o);
    ASSERT_FALSE(r.vps.empty()) << "cap " << cap;
    int k = -1;
    double best = 180;
    for (std::size_t j = 0; j < r.vps.size(); ++j) {
      const double e = test::vp_angle_deg(v, r.vps[j], kF, kPx, kPy);
      if (e < best) best = e, k = int(j);
    }
    EXPECT_LT(best, 0.1) << "cap " << cap;
    for (std::size_t j = 0; j < n_exact; ++j) EXPECT_EQ(r.assignment[j], k) << "cap " << cap;
    for (std::size_t j = n_exact; j < s.size(); ++j)
      if (cap > 0)
        EXPECT_NE(r.assignment[j], k) << "short segment " << j;
      else
        EXPECT_EQ(r.assignment[j], k) << "short segment " << j;
  }
}

TEST(VpDetection, RejectsBadOptions) {
  VpOptions o;
  o.threshold = -1;
  EXPECT_THROW(detect_vps({}, o), Error);
  o = {};
  o.threshold = std::nan("");
  EXPECT_THROW(detect_vps({}, o), Error);
  o = {};
  o.min_support = 1;
  EXPECT_THROW(detect_vps({}, o), Error);
  o = {};
  o.label_cost = -1;
  EXPECT_THROW(detect_vps({}, o), Error);
  o = {};
  o.length_weight = -0.5;
  EXPECT_THROW(detect_vps({}, o), Error);
  o.length_weight = 5;
  EXPECT_THROW(detect_vps({}, o), Error);
  o = {};
  o.max_angle_deg = -1;
  EXPECT_THROW(detect_vps({}, o), Error);
  o.max_angle_deg = 90;
  EXPECT_THROW(detect_vps({}, o), Error);
}

}  // namespace
}  // namespace dlsd::refine
