// LSD on an external field as the detector hands it over (issue 22): float planes read where
// they lie, and the NFA's image-gradient angles given instead of recomputed. Each entry must give
// what the double computation gives, bit for bit.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <limits>
#include <random>

#include "dlsd/error.hpp"
#include "dlsd/lsd/lsd.hpp"

namespace {

using dlsd::Image;
using dlsd::ImageView;
using namespace dlsd::lsd;

// A scene with a few bright quadrilaterals and noise, and a surrogate-like field of it: the
// magnitude of a blurred edge map, the level-line angle of the image gradient.
struct Scene {
  Image<float> img, mag, ang;
};

Scene make_scene(int w, int h, unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<float> noise(0.0f, 3.0f);
  Scene s{Image<float>(w, h), Image<float>(w, h), Image<float>(w, h, kNotDef)};
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      const bool a = x > w / 5 && x < w / 2 && y > h / 4 && y < 3 * h / 4;
      const bool b = x + y > w && x - y < w / 3;
      s.img(x, y) = std::round(std::clamp(60.0f + 90.0f * a + 70.0f * b + noise(rng), 0.0f, 255.0f));
    }
  for (int y = 1; y < h; ++y)
    for (int x = 1; x < w; ++x) {
      const double gx = (s.img(x, y) + s.img(x, y - 1)) - (s.img(x - 1, y) + s.img(x - 1, y - 1));
      const double gy = (s.img(x, y) + s.img(x - 1, y)) - (s.img(x, y - 1) + s.img(x - 1, y - 1));
      const double m = std::sqrt(gx * gx + gy * gy) / 2;
      s.mag(x, y) = float(std::max(0.0, 5.0 - std::abs(m - 60) / 12));
      if (s.mag(x, y) > 1)
        s.ang(x, y) = float(std::atan2(-gx, gy) + (std::atan2(-gx, gy) < 0 ? 2 * M_PI : 0));
    }
  return s;
}

// pytlsd's gradient of grad_nfa, written out in doubles (facts 4.3, 4.4): backward 2x2 window,
// gx = (b + d) - (a + c), gy = (c + d) - (a + b) via com1 = d - a, com2 = b - c, |g| = |(gx,
// gy)| / 2, NOTDEF at or below quant / sin(ang_th), angle atan2(-gx, gy).
Image<double> nfa_angles_in_doubles(const Image<float>& img) {
  const int w = img.width(), h = img.height();
  const double thr = 2.0 / std::sin(M_PI * 22.5 / 180.0);
  Image<double> out(w, h, double(kNotDef));
  for (int y = 1; y < h; ++y)
    for (int x = 1; x < w; ++x) {
      const double a = img(x - 1, y - 1), b = img(x, y - 1), c = img(x - 1, y), d = img(x, y);
      const double com1 = d - a, com2 = b - c;
      const double gx = com1 + com2, gy = com1 - com2;
      if (std::sqrt((gx * gx + gy * gy) / 4.0) <= thr) continue;
      out(x, y) = std::atan2(-gx, gy);
    }
  return out;
}

void expect_same(const Result& a, const Result& b, const char* what) {
  ASSERT_EQ(a.lines.size(), b.lines.size()) << what;
  ASSERT_GT(a.lines.size(), 2u) << what;
  for (std::size_t i = 0; i < a.lines.size(); ++i) {
    const Detection &p = a.lines[i], &q = b.lines[i];
    EXPECT_EQ(std::memcmp(&p.seg, &q.seg, sizeof p.seg), 0) << what << " line " << i;
    EXPECT_EQ(p.width, q.width) << what;
    EXPECT_EQ(p.p, q.p) << what;
    EXPECT_EQ(p.log_nfa, q.log_nfa) << what;
  }
}

// The same planes in views whose rows are padded (stride > width).
struct Padded {
  std::vector<float> buf;
  ImageView<const float> view;
  explicit Padded(const Image<float>& im, int pad = 7) {
    const int w = im.width(), h = im.height();
    buf.assign(std::size_t(w + pad) * h, 12345.0f);
    for (int y = 0; y < h; ++y)
      std::copy_n(im.data() + std::size_t(y) * w, w, buf.data() + std::size_t(y) * (w + pad));
    view = ImageView<const float>(buf.data(), w, h, w + pad);
  }
};

}  // namespace

TEST(LsdFloatField, NfaGradientEqualsTheDoubleGradient) {
  const Scene s = make_scene(120, 90, 1);
  const Image<double> want = nfa_angles_in_doubles(s.img);
  const NfaGradient got = nfa_gradient(s.img, pytlsd_options(true));
  ASSERT_EQ(got.width(), want.width());
  ASSERT_EQ(got.height(), want.height());
  EXPECT_EQ(std::memcmp(got.image().data, s.img.data(), s.img.vec().size() * sizeof(float)), 0);
  std::size_t defined = 0;
  for (int y = 0; y < want.height(); ++y)
    for (int x = 0; x < want.width(); ++x) {
      const double a = got.angle(x, y);
      ASSERT_EQ(std::memcmp(&a, &want(x, y), sizeof(double)), 0) << x << "," << y;
      defined += want(x, y) != double(kNotDef);
    }
  EXPECT_GT(defined, 500u);
  EXPECT_THROW(nfa_gradient(Image<float>{}, pytlsd_options(true)), dlsd::Error);
}

TEST(LsdFloatField, GivenNfaAnglesEqualThoseOfTheImage) {
  for (unsigned seed : {1u, 2u, 3u}) {
    const Scene s = make_scene(160, 120, seed);
    const Options o = pytlsd_options(true);
    const Result from_image = detect(s.img.view(), GradientField{s.mag.view(), s.ang.view()}, o);
    // Given, the gradient replaces the image, which is not even needed.
    const NfaGradient na = nfa_gradient(s.img, o);
    const Result given = detect(ImageView<const float>{}, GradientField{s.mag.view(), s.ang.view(), &na}, o);
    expect_same(from_image, given, "given angles");
    // Rescoring moved segments: the same scores either way, and with the field left out.
    std::vector<Detection> moved = from_image.lines;
    for (Detection& d : moved) d.seg = {d.seg.x1 + 0.3, d.seg.y1 - 0.2, d.seg.x2 + 0.3, d.seg.y2 - 0.2};
    const std::vector<double> a = rescore(s.img.view(), GradientField{s.mag.view(), s.ang.view()}, moved, o);
    const std::vector<double> b = rescore({}, GradientField{{}, {}, &na}, moved, o);
    EXPECT_EQ(a, b);
  }
}

// GradientField::nfa_offset moves the rectangle onto the NFA gradient's grid. A vertical step
// between columns 20 and 21: pytlsd's backward window defines only column 21 (pixels 20 and 21).
// A 1 px wide segment at x = 20.4 covers column 20 of the field, where the window holds no
// gradient; moved by 0.5 it covers column 21, every pixel aligned. Offset 0 is the rectangle's own
// pixels (what detect and rescore did before the offset existed).
TEST(LsdFloatField, NfaOffsetCountsTheWindowsInTheMovedRectangle) {
  const int w = 48, h = 64;
  Image<float> img(w, h, 50.0f);
  for (int y = 0; y < h; ++y)
    for (int x = 21; x < w; ++x) img(x, y) = 150.0f;
  const Options o = pytlsd_options(true);
  const NfaGradient na = nfa_gradient(img, o);
  EXPECT_NE(na.angle(21, 30), double(kNotDef));
  EXPECT_EQ(na.angle(20, 30), double(kNotDef));
  EXPECT_EQ(na.angle(22, 30), double(kNotDef));
  // Level-line direction of the step (dark on the left): upwards in pytlsd's negated window.
  const double theta = na.angle(21, 30);
  const Detection d{{20.4, theta < 0 ? 55.0 : 5.0, 20.4, theta < 0 ? 5.0 : 55.0}, 1.0, 0.125, 0.0};
  GradientField gf{{}, {}, &na};
  const double own = rescore({}, gf, {d}, o)[0];
  gf.nfa_offset = 0.5;
  const double moved = rescore({}, gf, {d}, o)[0];
  EXPECT_LT(own, 0.0) << "no aligned pixel on column 20";
  EXPECT_GT(moved, 30.0) << "51 of 51 pixels aligned on column 21";
  gf.nfa_offset = -0.5;  // column 19: nothing
  EXPECT_LT(rescore({}, gf, {d}, o)[0], 0.0);
}

// GradientField::second: a 4-level vertical step (|g| = 4 on column 21, under rho = 5.2) is
// NOTDEF for the validation at quant 2, so the field's segment along it is rejected; a second
// gradient of the same image at quant 1 (rho 2.6) validates it, only when the segment is at
// least second_min_length long or, shorter, scores at least second_short_log_nfa there, and
// rescore follows the same rule.
TEST(LsdFloatField, SecondValidationKeepsLongCandidatesTheFirstRejects) {
  const int w = 48, h = 64;
  Image<float> img(w, h, 50.0f);
  for (int y = 0; y < h; ++y)
    for (int x = 21; x < w; ++x) img(x, y) = 54.0f;
  const Options o = pytlsd_options(true);
  Options low = o;
  low.quant = 1.0;
  const NfaGradient na = nfa_gradient(img, o), faint = nfa_gradient(na, low);
  EXPECT_EQ(na.angle(21, 30), double(kNotDef));
  ASSERT_NE(faint.angle(21, 30), double(kNotDef));
  EXPECT_EQ(faint.image().data, na.image().data) << "the second gradient shares the image";
  // The field: one column of full magnitude along the step, with the step's level-line angle.
  Image<float> mag(w, h, 0.0f), ang(w, h, kNotDef);
  for (int y = 4; y < h - 4; ++y) mag(21, y) = 5.0f, ang(21, y) = float(faint.angle(21, y));
  GradientField gf{mag.view(), ang.view(), &na};
  EXPECT_TRUE(detect({}, gf, o).lines.empty()) << "the first validation alone rejects the step";
  gf.second = &faint;
  const Result r = detect({}, gf, o);
  ASSERT_EQ(r.lines.size(), 1u);
  EXPECT_TRUE(r.lines[0].second);
  EXPECT_NEAR(r.lines[0].seg.x1, 21.0, 0.5);
  EXPECT_GT(r.lines[0].seg.length(), 50.0);
  EXPECT_EQ(rescore({}, gf, r.lines, o)[0], r.lines[0].log_nfa);
  gf.second_min_length = 100;  // longer than the segment: no second chance
  EXPECT_TRUE(detect({}, gf, o).lines.empty());
  EXPECT_LT(rescore({}, gf, r.lines, o)[0], 0.0);
  // Shorter than second_min_length: kept when its score there reaches second_short_log_nfa.
  const double score = r.lines[0].log_nfa;
  gf.second_short_log_nfa = score - 1;
  const Result short_kept = detect({}, gf, o);
  ASSERT_EQ(short_kept.lines.size(), 1u);
  EXPECT_TRUE(short_kept.lines[0].second);
  EXPECT_EQ(short_kept.lines[0].log_nfa, score);
  EXPECT_EQ(rescore({}, gf, r.lines, o)[0], score);
  gf.second_short_log_nfa = score + 1;
  EXPECT_TRUE(detect({}, gf, o).lines.empty());
  EXPECT_LT(rescore({}, gf, r.lines, o)[0], 0.0);
  // defer_short: the same candidate is kept for the caller to judge, marked deferred, with its
  // score there; rescore still applies the rule. Those that pass the rule are not deferred.
  gf.defer_short = true;
  const Result deferred = detect({}, gf, o);
  ASSERT_EQ(deferred.lines.size(), 1u);
  EXPECT_TRUE(deferred.lines[0].deferred);
  EXPECT_TRUE(deferred.lines[0].second);
  EXPECT_EQ(deferred.lines[0].log_nfa, score);
  EXPECT_LT(rescore({}, gf, deferred.lines, o)[0], 0.0);
  gf.second_short_log_nfa = score - 1;
  EXPECT_FALSE(detect({}, gf, o).lines.at(0).deferred);
  gf.second_min_length = 0;  // long: epsilon's rule, never deferred
  EXPECT_FALSE(detect({}, gf, o).lines.at(0).deferred);
  gf.defer_short = false, gf.second_min_length = 100;
  gf.second_short_log_nfa = -1;
  EXPECT_THROW(detect({}, gf, o), dlsd::Error);
  gf.second_short_log_nfa = std::numeric_limits<double>::infinity();
  // A strong step passes the first validation: not marked second, whatever the second says.
  for (int y = 0; y < h; ++y)
    for (int x = 21; x < w; ++x) img(x, y) = 150.0f;
  const NfaGradient strong = nfa_gradient(img, o), strong_low = nfa_gradient(strong, low);
  GradientField sg{mag.view(), ang.view(), &strong};
  sg.second = &strong_low;
  for (int y = 4; y < h - 4; ++y) ang(21, y) = float(strong.angle(21, y));
  const Result rs = detect({}, sg, o);
  ASSERT_EQ(rs.lines.size(), 1u);
  EXPECT_FALSE(rs.lines[0].second);
  EXPECT_THROW(detect({}, GradientField{mag.view(), ang.view(), nullptr, 0, &faint}, o), dlsd::Error);
}

TEST(LsdFloatField, PaddedViewsEqualContiguousPlanes) {
  const Scene s = make_scene(150, 100, 4);
  for (const bool gnfa : {false, true}) {
    const Options o = pytlsd_options(gnfa);
    const Padded img(s.img), mag(s.mag), ang(s.ang);
    const Result a = detect(s.img.view(), GradientField{s.mag.view(), s.ang.view()}, o);
    const Result b = detect(img.view, GradientField{mag.view, ang.view}, o);
    expect_same(a, b, gnfa ? "padded, grad_nfa" : "padded");
  }
}

TEST(LsdFloatField, BadPlanesAreStillRejected) {
  Scene s = make_scene(64, 48, 5);
  const Options o = pytlsd_options(true);
  const NfaGradient small = nfa_gradient(Image<float>(10, 10), o);
  EXPECT_THROW(detect({}, GradientField{s.mag.view(), s.ang.view(), &small}, o), dlsd::Error);
  Image<float> bad = s.img;
  bad(5, 5) = NAN;
  EXPECT_THROW(nfa_gradient(bad, o), dlsd::Error);
  EXPECT_THROW(detect({}, GradientField{s.mag.view(), s.ang.view()}, o), dlsd::Error);  // no image, no angles
  s.mag(3, 3) = -1;
  EXPECT_THROW(detect(s.img.view(), GradientField{s.mag.view(), s.ang.view()}, o), dlsd::Error);
  s.mag(3, 3) = 0;
  s.ang(4, 4) = NAN;
  EXPECT_THROW(detect(s.img.view(), GradientField{s.mag.view(), s.ang.view()}, o), dlsd::Error);
  // The same in the last columns of a width that is not a multiple of four (the checks run four
  // pixels at a time, then one by one).
  Scene t = make_scene(66, 48, 6);
  EXPECT_NO_THROW(detect(t.img.view(), GradientField{t.mag.view(), t.ang.view()}, o));
  t.mag(65, 7) = -1;
  EXPECT_THROW(detect(t.img.view(), GradientField{t.mag.view(), t.ang.view()}, o), dlsd::Error);
  t.mag(65, 7) = 0;
  t.ang(64, 9) = INFINITY;
  EXPECT_THROW(detect(t.img.view(), GradientField{t.mag.view(), t.ang.view()}, o), dlsd::Error);
}
