// Homography estimation from line matches: a planted homography is recovered from exact (and
// partly corrupted) correspondences; LBD matching of an image with itself pairs each line with itself.
#include <gtest/gtest.h>

#include <random>

#include "dlsd/error.hpp"
#include "dlsd/eval/homography_est.hpp"
#include "dlsd/eval/lbd.hpp"

namespace {

using namespace dlsd;
using namespace dlsd::eval;

Mat3 planted() {
  Mat3 H;
  H << 0.9, 0.12, 25, -0.08, 1.05, -12, 2e-4, -1e-4, 1;
  return H;
}

// b: random segments in image 1; a = H b (image 0).
void make_lines(const Mat3& H, int n, Segments& a, Segments& b, std::mt19937& rng) {
  std::uniform_real_distribution<double> X(0, 640), Y(0, 480);
  for (int i = 0; i < n; ++i) {
    const Segment s{X(rng), Y(rng), X(rng), Y(rng)};
    b.push_back(s);
    a.push_back(warp_segment(H, s));
  }
}

TEST(EvalHomography, MinimalSolverIsExact) {
  std::mt19937 rng(1);
  Segments a, b;
  make_lines(planted(), 4, a, b, rng);
  Mat3 H;
  ASSERT_TRUE(homography_from_lines(a, b, {}, H));
  H /= H(2, 2);
  EXPECT_LT((H - planted()).norm(), 1e-8);
  for (std::size_t k = 0; k < 4; ++k) EXPECT_LT(line_residual(H, a[k], b[k]), 1e-8);
}

TEST(EvalHomography, RansacRecoversPlantedHomography) {
  std::mt19937 rng(2);
  Segments a, b;
  make_lines(planted(), 60, a, b, rng);
  // 30 % outliers: partners replaced by unrelated segments.
  std::uniform_real_distribution<double> X(0, 640), Y(0, 480);
  for (std::size_t k = 0; k < a.size(); k += 3) a[k] = {X(rng), Y(rng), X(rng), Y(rng)};
  const RansacResult r = ransac_line_homography(a, b);
  ASSERT_TRUE(r.success);
  EXPECT_GE(r.inliers.size(), 40u);
  const Mat3 Hgt01 = planted().inverse();  // the planted H maps image 1 -> image 0
  EXPECT_LT(corner_error(r.H, Hgt01, {640, 480}), 1e-6);
  const HEstimate h = evaluate_homography(a, b, Hgt01, {640, 480});
  EXPECT_TRUE(h.correct);
  // A wrong ground truth (shifted by 10 px) is judged incorrect.
  Mat3 shifted = Hgt01;
  shifted.row(0) += 10 * shifted.row(2);
  EXPECT_FALSE(evaluate_homography(a, b, shifted, {640, 480}).correct);
  // Fewer than 3 matches: score 0 without an estimate.
  EXPECT_FALSE(evaluate_homography({a[0], a[1]}, {b[0], b[1]}, Hgt01, {640, 480}).correct);
}

TEST(EvalHomography, CornerErrorOfInverseIsZero) {
  EXPECT_NEAR(corner_error(planted().inverse(), planted(), {640, 480}), 0, 1e-9);
  Mat3 t = Mat3::Identity();
  t(0, 2) = 3;
  EXPECT_NEAR(corner_error(t, Mat3::Identity(), {640, 480}), 3, 1e-12);
  RansacOptions bad;
  bad.confidence = 1.5;
  EXPECT_THROW(ransac_line_homography({}, {}, bad), Error);
}

TEST(EvalLbd, SelfMatchingPairsLinesWithThemselves) {
  // Synthetic image: rectangles of different grey levels and sizes.
  Image<std::uint8_t> img(320, 240, 40);
  std::mt19937 rng(5);
  std::uniform_int_distribution<int> noise(0, 25);
  for (int y = 0; y < 240; ++y)
    for (int x = 0; x < 320; ++x) img(x, y) = std::uint8_t(30 + noise(rng));
  Segments segs;
  for (int r = 0; r < 10; ++r) {
    const int x0 = 10 + (r % 5) * 60, y0 = 15 + (r / 5) * 110, w = 30 + 4 * r, h = 60 + 3 * (r % 4);
    const std::uint8_t v = std::uint8_t(90 + 15 * r);
    for (int y = y0; y < y0 + h; ++y)
      for (int x = x0; x < x0 + w; ++x) img(x, y) = std::uint8_t(v + noise(rng));
    segs.push_back({double(x0), double(y0), double(x0 + w - 1), double(y0)});
    segs.push_back({double(x0), double(y0), double(x0), double(y0 + h - 1)});
  }
  const LineDescriptors d = lbd_describe(img.view(), segs);
  ASSERT_EQ(d.rows.size(), segs.size());
  const auto m = match_descriptors(d, d);
  int correct = 0;
  for (auto [i, j] : m) correct += i == j;
  EXPECT_GE(correct, int(segs.size()) * 8 / 10);
  EXPECT_EQ(correct, int(m.size()));
}

}  // namespace
