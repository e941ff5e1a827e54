// Hand-computed cases for the line-detection metrics (deeplsd-facts.md 8.2 - 8.5).
#include <gtest/gtest.h>

#include <algorithm>
#include <numeric>
#include <random>
#include <set>

#include "dlsd/error.hpp"
#include "dlsd/eval/assignment.hpp"
#include "dlsd/eval/distances.hpp"
#include "dlsd/eval/line_metrics.hpp"

namespace {

using namespace dlsd;
using namespace dlsd::eval;

// A grid of horizontal and vertical segments, 40 px apart (so that only partners can match).
Segments grid_segments() {
  Segments s;
  for (int i = 0; i < 6; ++i) s.push_back({60.0 + 80 * i, 40.0 + 60 * i, 120.0 + 80 * i, 40.0 + 60 * i});
  for (int i = 0; i < 6; ++i) s.push_back({50.0 + 90 * i, 100.0, 50.0 + 90 * i, 170.0 + 10 * i});
  return s;
}

TEST(EvalClip, HandCases) {
  const ImageSize sz{640, 480};
  Segment a{-10, 50, 90, 50};  // left endpoint outside x >= 0
  EXPECT_TRUE(clip_segment(a, sz));
  EXPECT_DOUBLE_EQ(a.x1, 0);
  EXPECT_DOUBLE_EQ(a.y1, 50);
  Segment b{600, 10, 700, 30};  // right endpoint beyond x <= 639: y interpolated at x = 639
  EXPECT_TRUE(clip_segment(b, sz));
  EXPECT_NEAR(b.x2, 639, 1e-12);
  EXPECT_NEAR(b.y2, 10 + 20 * 39.0 / 100.0, 1e-12);
  Segment c{-5, 10, -1, 200};  // both outside x >= 0
  EXPECT_FALSE(clip_segment(c, sz));
  Segment d{630, 100, 645, 100};  // 9 px left after clipping < 10
  EXPECT_FALSE(clip_segment(d, sz));
  Segment e{100, -50, 100, 530};  // crosses both horizontal borders
  EXPECT_TRUE(clip_segment(e, sz));
  EXPECT_NEAR(e.y1, 0, 1e-12);
  EXPECT_NEAR(e.y2, 479, 1e-12);
}

TEST(EvalDistances, KnownShift) {
  const Segments a{{100, 100, 200, 100}};
  // Perpendicular shift by 2: struct = (2 + 2) / 2, orth = (2 + 2 + 2 + 2) / 2.
  const Segments perp{{100, 102, 200, 102}};
  EXPECT_DOUBLE_EQ(structural_distance(a, perp)(0, 0), 2.0);
  EXPECT_DOUBLE_EQ(orthogonal_distance(a, perp)(0, 0), 4.0);
  // Reversed endpoints do not change either distance.
  const Segments rev{{200, 102, 100, 102}};
  EXPECT_DOUBLE_EQ(structural_distance(a, rev)(0, 0), 2.0);
  EXPECT_DOUBLE_EQ(orthogonal_distance(a, rev)(0, 0), 4.0);
  // Collinear shift by 3 along the line: struct 3, orth 0, overlap 0.97.
  const Segments along{{103, 100, 203, 100}};
  EXPECT_DOUBLE_EQ(structural_distance(a, along)(0, 0), 3.0);
  EXPECT_DOUBLE_EQ(orthogonal_distance(a, along)(0, 0), 0.0);
  EXPECT_NEAR(symmetric_overlap(a, along)(0, 0), 0.97, 1e-12);
  // Low overlap (shifted by 60 of 100 px): orth replaced by the matrix maximum (here 4, from perp).
  const Segments two{{160, 100, 260, 100}, {100, 102, 200, 102}};
  const Matrix o = orthogonal_distance(a, two);
  EXPECT_DOUBLE_EQ(o(0, 0), 4.0);
  EXPECT_DOUBLE_EQ(o(0, 1), 4.0);
  // Angle of a 45 degree segment against a horizontal one.
  const Segments diag{{100, 100, 150, 150}};
  EXPECT_NEAR(angular_distance(a, diag)(0, 0), M_PI / 4, 1e-7);
}

TEST(EvalMetrics, IdentityGivesRepeatabilityOneAndZeroError) {
  const Segments s = grid_segments();
  const PairMetrics p = evaluate_pair(s, s, Mat3::Identity(), {640, 480});
  EXPECT_EQ(p.common.lines0.size(), s.size());
  for (LineDistance d : {LineDistance::Structural, LineDistance::Orthogonal}) {
    const DistanceMetrics& m = p.get(d);
    ASSERT_EQ(m.matches.size(), s.size()) << to_string(d);
    for (const Match& x : m.matches) EXPECT_EQ(x.i0, x.i1);
    for (double r : m.rep) EXPECT_DOUBLE_EQ(r, 1.0);
    for (double l : m.loc) EXPECT_NEAR(l, 0.0, 1e-12);
  }
}

TEST(EvalMetrics, TranslationPlusKnownShift) {
  // H translates by (7, -4); lines1 = H(lines0) moved by 1.5 px along the normal of each line.
  Mat3 H = Mat3::Identity();
  H(0, 2) = 7;
  H(1, 2) = -4;
  const Segments s0 = grid_segments();
  Segments s1;
  for (const Segment& l : s0) {
    Segment w = warp_segment(H, l);
    const bool horizontal = l.y1 == l.y2;
    if (horizontal)
      w.y1 += 1.5, w.y2 += 1.5;
    else
      w.x1 += 1.5, w.x2 += 1.5;
    s1.push_back(w);
  }
  const PairMetrics p = evaluate_pair(s0, s1, H, {640, 480});
  ASSERT_EQ(p.structural.matches.size(), s0.size());
  ASSERT_EQ(p.orthogonal.matches.size(), s0.size());
  for (const Match& x : p.structural.matches) EXPECT_NEAR(x.distance, 1.5, 1e-9);
  for (const Match& x : p.orthogonal.matches) EXPECT_NEAR(x.distance, 3.0, 1e-9);
  // Struct: 0 at t = 1, all from t = 2; orth: 0 at t = 1, 2, all from t = 3.
  EXPECT_EQ(p.structural.rep, (std::array<double, 5>{0, 1, 1, 1, 1}));
  EXPECT_EQ(p.orthogonal.rep, (std::array<double, 5>{0, 0, 1, 1, 1}));
  EXPECT_NEAR(p.structural.loc[2], 1.5, 1e-9);
  EXPECT_NEAR(p.orthogonal.loc[2], 3.0, 1e-9);
  const AggregateMetrics a = aggregate({p, p});
  EXPECT_NEAR(a.struct_loc[2], 1.5, 1e-9);
  EXPECT_DOUBLE_EQ(a.num_lines, double(s0.size()));
}

TEST(EvalMetrics, NoMatchesCountsZeroRepAndSkipsLoc) {
  const Segments s0{{100, 100, 200, 100}};
  const Segments s1{{100, 300, 200, 300}};  // 200 px away
  const PairMetrics none = evaluate_pair(s0, s1, Mat3::Identity(), {640, 480});
  EXPECT_TRUE(none.structural.matches.empty());
  EXPECT_EQ(none.structural.rep[4], 0.0);
  EXPECT_TRUE(std::isnan(none.structural.loc[0]));
  const PairMetrics same = evaluate_pair(s0, s0, Mat3::Identity(), {640, 480});
  const AggregateMetrics a = aggregate({none, same});
  EXPECT_DOUBLE_EQ(a.struct_rep[0], 0.5);
  EXPECT_DOUBLE_EQ(a.struct_loc[0], 0.0);
}

// Hungarian vs brute force over all injections on small random matrices.
TEST(EvalAssignment, MatchesBruteForce) {
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> U(0, 10);
  for (int trial = 0; trial < 200; ++trial) {
    const int nr = 1 + trial % 5, nc = 1 + (trial / 5) % 5;
    Eigen::MatrixXd c(nr, nc);
    for (int i = 0; i < nr; ++i)
      for (int j = 0; j < nc; ++j) c(i, j) = trial % 3 == 0 ? std::floor(U(rng)) : U(rng);
    const auto a = linear_sum_assignment(c);
    ASSERT_EQ(int(a.size()), std::min(nr, nc));
    double got = 0;
    for (auto [i, j] : a) got += c(i, j);
    // Brute force: permute the larger dimension.
    const bool t = nr > nc;
    const int small = std::min(nr, nc), big = std::max(nr, nc);
    std::vector<int> perm(static_cast<std::size_t>(big));
    std::iota(perm.begin(), perm.end(), 0);
    double best = 1e300;
    do {
      double s = 0;
      for (int k = 0; k < small; ++k) s += t ? c(perm[std::size_t(k)], k) : c(k, perm[std::size_t(k)]);
      best = std::min(best, s);
    } while (std::next_permutation(perm.begin(), perm.end()));
    EXPECT_NEAR(got, best, 1e-9) << "trial " << trial;
  }
  EXPECT_THROW(linear_sum_assignment(Eigen::MatrixXd::Constant(2, 2, std::nan(""))), Error);
}

// The per-component solve equals one Hungarian on the whole gated matrix (facts 8.4).
TEST(EvalMetrics, ComponentMatchingEqualsFullAssignment) {
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> X(0, 600), Y(0, 440), A(0, M_PI), L(15, 80), J(-2.5, 2.5);
  for (int trial = 0; trial < 5; ++trial) {
    Segments a, b;
    for (int k = 0; k < 150; ++k) {
      const double cx = X(rng), cy = Y(rng), an = A(rng), l = L(rng);
      const Segment s{cx - l * std::cos(an), cy - l * std::sin(an), cx + l * std::cos(an),
                      cy + l * std::sin(an)};
      a.push_back(s);
      if (k % 4 != 3) b.push_back({s.x1 + J(rng), s.y1 + J(rng), s.x2 + J(rng), s.y2 + J(rng)});
      if (k % 5 == 0)
        b.push_back({s.x2 + J(rng), s.y2 + J(rng), s.x1 + J(rng), s.y1 + J(rng)});  // near-duplicate
    }
    for (LineDistance ld : {LineDistance::Structural, LineDistance::Orthogonal}) {
      const auto got = match_segments(a, b, ld);
      const Matrix d = ld == LineDistance::Structural ? structural_distance(a, b) : orthogonal_distance(a, b);
      const Matrix ang = angular_distance(a, b), ov = symmetric_overlap(a, b);
      Matrix m = d;
      for (Eigen::Index i = 0; i < m.rows(); ++i)
        for (Eigen::Index j = 0; j < m.cols(); ++j)
          if (d(i, j) > 5 || ang(i, j) > M_PI / 6 || ov(i, j) <= 0.5) m(i, j) = 100000;
      std::set<std::pair<int, int>> full, comp;
      for (auto [i, j] : linear_sum_assignment(m))
        if (m(i, j) < 100000) full.insert({i, j});
      for (const Match& x : got) comp.insert({x.i0, x.i1});
      EXPECT_EQ(full, comp) << "trial " << trial << " " << to_string(ld);
      EXPECT_GT(comp.size(), 50u);
    }
  }
}

TEST(EvalMetrics, RejectsBadParameters) {
  MatchOptions o;
  o.dist_thresh = std::nan("");
  EXPECT_THROW(match_segments({{0, 0, 10, 0}}, {{0, 0, 10, 0}}, LineDistance::Structural, o), Error);
  Mat3 sing = Mat3::Zero();
  EXPECT_THROW(evaluate_pair({}, {}, sing, {640, 480}), Error);
  EXPECT_THROW(evaluate_pair({{0, 0, std::nan(""), 0}}, {}, Mat3::Identity(), {640, 480}), Error);
}

}  // namespace
