// The oriented level-line angle built from AF + the image gradient must agree with the angle
// convention of pytlsd's own gradient, atan2(-gx, gy) (facts 4.2), on synthetic edges whose
// direction is known.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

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
