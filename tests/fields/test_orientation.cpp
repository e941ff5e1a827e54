// The oriented level-line angle built from AF + the image gradient must agree with the angle
// convention of pytlsd's own gradient, atan2(-gx, gy) (facts 4.2), on synthetic edges whose
// direction is known.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <numbers>
#include <opencv2/imgproc.hpp>
#include <random>
#include <vector>

#include "dlsd/fields/orientation.hpp"

namespace {

constexpr double kPi = std::numbers::pi;

double wrap2pi(double a) {
  a = std::fmod(a, 2 * kPi);
  return a < 0 ? a + 2 * kPi : a;
}
double circ_dist(double a, double b) {
  const double d = std::fmod(std::fabs(a - b), 2 * kPi);
  return std::min(d, 2 * kPi - d);
}

// Image with a straight step edge through the centre at angle `line_dir`, bright on the side
// the normal (cos(line_dir + pi/2), sin(...)) points to when `bright_left` is false.
dlsd::Image<std::uint8_t> step_image(int w, int h, double line_dir, bool flip) {
  dlsd::Image<std::uint8_t> img(w, h);
  const double nx = -std::sin(line_dir), ny = std::cos(line_dir);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      const double s = (x - w / 2.0) * nx + (y - h / 2.0) * ny;
      img(x, y) = ((s > 0) != flip) ? 200 : 40;
    }
  return img;
}

}  // namespace

TEST(Orientation, MatchesPytlsdGradientConvention) {
  for (double deg : {0.0, 17.0, 45.0, 90.0, 123.0, 179.0}) {
    for (bool flip : {false, true}) {
      const double dir = deg * kPi / 180;
      const int w = 64, h = 48;
      const auto img = step_image(w, h, dir, flip);
      dlsd::Image<float> af(w, h, float(std::fmod(dir, kPi)));
      const auto o = dlsd::fields::oriented_level_angle(af.view(), img.view(), false);
      // Expected: pytlsd level-line angle atan2(-gx, gy) with the true gradient (gx, gy),
      // which points from dark to bright along +-normal.
      const double gx = -std::sin(dir) * (flip ? -1 : 1), gy = std::cos(dir) * (flip ? -1 : 1);
      const double expect = wrap2pi(std::atan2(-gx, gy));
      const int cx = w / 2, cy = h / 2;
      EXPECT_LT(circ_dist(o(cx, cy), expect), 1e-5) << "deg " << deg << " flip " << flip;
      EXPECT_GE(o(cx, cy), 0.0f);
      EXPECT_LT(o(cx, cy), float(2 * kPi));
    }
  }
}

TEST(Orientation, MaskSetsFirstRowAndColumn) {
  const auto img = step_image(16, 12, 0.3, false);
  dlsd::Image<float> af(16, 12, 0.3f);
  const auto o = dlsd::fields::oriented_level_angle(af.view(), img.view(), true);
  for (int x = 0; x < 16; ++x) EXPECT_EQ(o(x, 0), -1024.0f);
  for (int y = 0; y < 12; ++y) EXPECT_EQ(o(0, y), -1024.0f);
  EXPECT_NE(o(5, 5), -1024.0f);
}

TEST(Orientation, LineOrientationFollowsField) {
  // A horizontal segment over a field oriented at 0 (level line pointing +x) keeps its
  // direction; reversed endpoints give the same orientation.
  dlsd::Image<float> o(40, 20, 0.0f);
  const dlsd::Segment s{5, 10, 30, 10}, r{30, 10, 5, 10};
  EXPECT_NEAR(dlsd::fields::line_orientation(s, o.view()), 0.0, 1e-12);
  EXPECT_NEAR(dlsd::fields::line_orientation(r, o.view()), 0.0, 1e-12);
  dlsd::Image<float> o2(40, 20, float(kPi));
  EXPECT_NEAR(std::fabs(dlsd::fields::line_orientation(s, o2.view())), kPi, 1e-6);
}

TEST(Orientation, NearestReadRoundsHalfToEven) {
  dlsd::Image<float> img(4, 1);
  for (int x = 0; x < 4; ++x) img(x, 0) = float(x);
  EXPECT_EQ(dlsd::fields::read_nearest(img.view(), 0.5, 0), 0.0f);
  EXPECT_EQ(dlsd::fields::read_nearest(img.view(), 1.5, 0), 2.0f);
  EXPECT_EQ(dlsd::fields::read_nearest(img.view(), 9.0, -3), 3.0f);
}

namespace {

// The orientation as it was written before the fast decision (issue 22): atan2 of every pixel's
// gradient, then the reference's comparison. The oracle of the bit-identity test below.
dlsd::Image<float> oriented_with_atan2(const dlsd::Image<float>& af, const dlsd::Image<std::uint8_t>& blur) {
  auto circ = [](double d) {
    d = std::fabs(d);
    return std::min(d, 2 * kPi - d);
  };
  auto pymod = [](double a, double m) {
    double r = std::fmod(a, m);
    if (r < 0) r += m;
    return r >= m ? 0.0 : r;
  };
  dlsd::Image<float> out(af.width(), af.height());
  for (int r = 0; r < af.height(); ++r)
    for (int c = 0; c < af.width(); ++c) {
      float dx = 0, dy = 0;
      if (c > 0) dx = float(blur(c, r) - blur(c - 1, r));
      if (c > 0 && r > 0) dx += float(blur(c, r - 1) - blur(c - 1, r - 1));
      if (r > 0) dy = float(blur(c, r) - blur(c, r - 1));
      if (r > 0 && c > 0) dy += float(blur(c - 1, r) - blur(c - 1, r - 1));
      const double t = std::atan2(dy * 0.5f, dx * 0.5f);
      const double g = pymod(float(af(c, r) - kPi / 2), kPi);
      const double theta = circ(t - g) < circ(t - g + kPi) ? g : g - kPi;
      const float v = float(pymod(theta - kPi / 2, 2 * kPi));
      out(c, r) = v >= float(2 * kPi) ? 0.0f : v;
    }
  return out;
}

}  // namespace

TEST(Orientation, FastDecisionIsBitIdenticalToAtan2) {
  // Random images (with flat patches: zero gradients) and random AF, plus AF values placed
  // exactly perpendicular to the image gradient (the near-ties the fast test hands back to the
  // comparison), against atan2 everywhere.
  std::mt19937 rng(7);
  std::uniform_int_distribution<int> px(0, 255);
  std::uniform_real_distribution<float> ang(0.0f, float(kPi));
  std::size_t ties = 0;
  for (int trial = 0; trial < 8; ++trial) {
    const int w = 97, h = 61;
    dlsd::Image<std::uint8_t> img(w, h);
    for (int y = 0; y < h; ++y)
      for (int x = 0; x < w; ++x)
        img(x, y) = std::uint8_t(trial % 2 && x < w / 3 ? 128 : px(rng) / (1 + trial));
    cv::Mat blur;
    cv::GaussianBlur(cv::Mat(h, w, CV_8UC1, img.data()), blur, cv::Size(7, 7), 1.0, 1.0,
                     cv::BORDER_REFLECT_101);
    dlsd::Image<std::uint8_t> b(w, h);
    for (int y = 0; y < h; ++y)
      for (int x = 0; x < w; ++x) b(x, y) = blur.at<std::uint8_t>(y, x);
    dlsd::Image<float> af(w, h);
    for (int y = 0; y < h; ++y)
      for (int x = 0; x < w; ++x) {
        af(x, y) = ang(rng);
        // Some values outside [0, pi) (the scalar path of the vectorized decision).
        if ((x + 2 * y) % 17 == 0) af(x, y) = 3 * af(x, y) - 1.0f;
        if (x > 0 && y > 0 && (x + y) % 3 == 0) {
          // The line direction along the gradient: AF - pi/2 is then perpendicular to it.
          const float dx = float(b(x, y) - b(x - 1, y) + b(x, y - 1) - b(x - 1, y - 1));
          const float dy = float(b(x, y) - b(x, y - 1) + b(x - 1, y) - b(x - 1, y - 1));
          double a = std::atan2(dy, dx);
          while (a < 0) a += kPi;
          while (a >= kPi) a -= kPi;
          af(x, y) = float(a);
          ++ties;
        }
      }
    const auto want = oriented_with_atan2(af, b);
    // The automatic choice, and both builds of the vectorized decision (AVX2 where the CPU has it).
    std::vector<dlsd::Image<float>> builds{
        dlsd::fields::oriented_level_angle(af.view(), img.view(), false),
        dlsd::fields::oriented_level_angle(af.view(), img.view(), false, false)};
    if (__builtin_cpu_supports("avx2"))
      builds.push_back(dlsd::fields::oriented_level_angle(af.view(), img.view(), false, true));
    for (const auto& got : builds)
      for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x)
          ASSERT_EQ(std::memcmp(&want(x, y), &got(x, y), sizeof(float)), 0)
              << "trial " << trial << " at " << x << "," << y << ": " << want(x, y) << " vs " << got(x, y);
  }
  EXPECT_GT(ties, 1000u);
}
