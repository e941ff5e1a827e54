// The DF/AF -> LSD path on fields rasterized from known segments, with an image whose edges are
// exactly those segments: every true segment must come back within 0.5 px (issue 7).
#include <gtest/gtest.h>

#include <cmath>
#include <map>
#include <numbers>
#include <random>
#include <string>

#include "dlsd/detector/lines_from_fields.hpp"
#include "dlsd/error.hpp"
#include "dlsd/fields/orientation.hpp"
#include "dlsd/gaussian_blur.hpp"
#include "dlsd/gt/rasterize.hpp"
#include "dlsd/lsd/lsd.hpp"

namespace {

using dlsd::Segment;
using dlsd::Segments;

struct Poly {
  std::vector<dlsd::Point2> v;  // convex, any orientation
};

bool inside(const Poly& p, double x, double y) {
  int sign = 0;
  for (std::size_t i = 0; i < p.v.size(); ++i) {
    const auto& a = p.v[i];
    const auto& b = p.v[(i + 1) % p.v.size()];
    const double c = (b.x - a.x) * (y - a.y) - (b.y - a.y) * (x - a.x);
    const int s = c > 0 ? 1 : -1;
    if (sign == 0)
      sign = s;
    else if (s != sign)
      return false;
  }
  return true;
}

// Pixel (x, y) covers [x - 0.5, x + 0.5] x [y - 0.5, y + 0.5]: value = polygon coverage
// (8 x 8 supersampling), bright polygon on a dark background.
dlsd::Image<std::uint8_t> render(const Poly& p, int w, int h) {
  dlsd::Image<std::uint8_t> img(w, h);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      int in = 0;
      for (int j = 0; j < 8; ++j)
        for (int i = 0; i < 8; ++i) in += inside(p, x - 0.5 + (i + 0.5) / 8, y - 0.5 + (j + 0.5) / 8);
      img(x, y) = std::uint8_t(40 + 160 * in / 64);
    }
  return img;
}

Segments edges(const Poly& p) {
  Segments s;
  for (std::size_t i = 0; i < p.v.size(); ++i) {
    const auto& a = p.v[i];
    const auto& b = p.v[(i + 1) % p.v.size()];
    s.push_back({a.x, a.y, b.x, b.y});
  }
  return s;
}

// Cross product of the segment's direction and (x, y) - its start: the side of the line the
// point is on (> 0: the side the rendering makes bright), times the segment's length.
double side(const Segment& l, double x, double y) {
  return (l.x2 - l.x1) * (y - l.y1) - (l.y2 - l.y1) * (x - l.x1);
}

double point_line_dist(double x, double y, const Segment& l) {
  return std::fabs(side(l, x, y)) / l.length();
}

double angle_diff_deg(const Segment& a, const Segment& b) {
  double d = std::fmod(std::fabs(a.angle() - b.angle()), std::numbers::pi);
  d = std::min(d, std::numbers::pi - d);
  return d * 180 / std::numbers::pi;
}

}  // namespace

class FieldsToLines : public ::testing::TestWithParam<double> {};

TEST_P(FieldsToLines, RecoversEveryEdge) {
  const double rot = GetParam() * std::numbers::pi / 180;
  const double cx = 80.3, cy = 60.7, hw = 45, hh = 30;
  Poly p;
  for (auto [sx, sy] : {std::pair{-1, -1}, {1, -1}, {1, 1}, {-1, 1}}) {
    const double x = sx * hw, y = sy * hh;
    p.v.push_back({cx + x * std::cos(rot) - y * std::sin(rot), cy + x * std::sin(rot) + y * std::cos(rot)});
  }
  const int w = 160, h = 120;
  const auto img = render(p, w, h);
  const Segments truth = edges(p);
  dlsd::gt::RasterOptions ro;
  ro.max_dist = 5;
  const auto field = dlsd::gt::rasterize(truth, w, h, ro);
  dlsd::detector::LineOptions opt;
  const auto res = dlsd::detector::lines_from_fields(img.view(), field.df.view(), field.af.view(), opt);
  ASSERT_EQ(res.lines.size(), truth.size()) << "rotation " << GetParam();
  for (const auto& t : truth) {
    bool found = false;
    for (const auto& d : res.lines) {
      const double e = std::max(point_line_dist(d.x1, d.y1, t), point_line_dist(d.x2, d.y2, t));
      if (e < 0.5 && angle_diff_deg(d, t) < 0.5 && d.length() > 0.8 * t.length()) found = true;
    }
    EXPECT_TRUE(found) << "edge (" << t.x1 << "," << t.y1 << ")-(" << t.x2 << "," << t.y2 << ") at rotation "
                       << GetParam();
  }
  for (double f : res.inlier_fraction) EXPECT_GT(f, 0.5);
}

INSTANTIATE_TEST_SUITE_P(Rotations, FieldsToLines, ::testing::Values(0.0, 12.5, 30.0, 71.0));

TEST(FieldsToLines, FilterDropsLinesTheFieldsContradict) {
  // Fields of a line where the image has none: with grad_nfa off LSD finds it on the fields,
  // and the filter keeps it (DF and AF agree); with the AF rotated by 90 degrees the filter drops it.
  const int w = 96, h = 64;
  dlsd::Image<std::uint8_t> img(w, h, 100);
  const Segments truth{{10, 32.2, 85, 30.1}};
  dlsd::gt::RasterOptions ro;
  ro.max_dist = 5;
  auto field = dlsd::gt::rasterize(truth, w, h, ro);
  dlsd::detector::LineOptions opt;
  opt.grad_nfa = false;
  const auto good = dlsd::detector::lines_from_fields(img.view(), field.df.view(), field.af.view(), opt);
  ASSERT_EQ(good.lines.size(), 1u);
  // With grad_nfa on, the flat image does not support the line.
  opt.grad_nfa = true;
  EXPECT_EQ(dlsd::detector::lines_from_fields(img.view(), field.df.view(), field.af.view(), opt).lines.size(),
            0u);
  // The filter alone, on a contradicting AF.
  dlsd::Image<float> oriented(w, h, float(std::numbers::pi / 2));
  EXPECT_LT(dlsd::detector::inlier_fraction(good.lines[0], field.df.view(), oriented.view(),
                                            dlsd::detector::Filtering::Normal),
            0.5);
}

// Issue 23: a strong, clean edge whose AF is off by 35 degrees (what the bundled model gives on
// some long or horizontal edges) passes LSD on the image gradient and must pass the filter: the
// image's own gradient confirms the direction. The reference's filter (filter_image_angle off)
// drops it; without grad_nfa the AF alone decides, as in the reference. On a flat image (no
// gradient angle defined) the same wrong AF still fails the filter.
TEST(FieldsToLines, ImageGradientConfirmsDirectionWhereTheAfIsOff) {
  const int w = 160, h = 64;
  dlsd::Image<std::uint8_t> img(w, h, 30);
  for (int y = 32; y < h; ++y)
    for (int x = 0; x < w; ++x) img(x, y) = 200;
  const Segments truth{{4, 31.5, 155, 31.5}};
  dlsd::gt::RasterOptions ro;
  ro.max_dist = 5;
  auto field = dlsd::gt::rasterize(truth, w, h, ro);
  for (std::size_t i = 0; i < field.af.size(); ++i)
    field.af.data()[i] = float(std::fmod(field.af.data()[i] + 35 * std::numbers::pi / 180, std::numbers::pi));
  dlsd::detector::LineOptions opt;
  const auto kept = dlsd::detector::lines_from_fields(img.view(), field.df.view(), field.af.view(), opt);
  ASSERT_EQ(kept.lines.size(), 1u);
  EXPECT_GT(kept.lines[0].length(), 140);
  opt.filter_image_angle = false;
  const auto ref = dlsd::detector::lines_from_fields(img.view(), field.df.view(), field.af.view(), opt);
  EXPECT_EQ(ref.lsd_count, kept.lsd_count);
  EXPECT_EQ(ref.lines.size(), 0u);
  const auto frame = dlsd::detector::make_frame(img.view(), field.df.view(), field.af.view(), opt);
  dlsd::lsd::Options lo;
  lo.variant = dlsd::lsd::Variant::Pytlsd;
  const dlsd::lsd::NfaGradient flat =
      dlsd::lsd::nfa_gradient(dlsd::Image<float>(w, h, 128.0f), lo);  // all NOTDEF
  EXPECT_EQ(flat.angle(w / 2, h / 2), double(dlsd::lsd::kNotDef));
  EXPECT_LT(dlsd::detector::inlier_fraction(kept.lines[0], field.df.view(), frame.oriented.view(),
                                            dlsd::detector::Filtering::Normal, &flat),
            0.5);
  EXPECT_GT(dlsd::detector::inlier_fraction(kept.lines[0], field.df.view(), frame.oriented.view(),
                                            dlsd::detector::Filtering::Normal, &frame.nfa),
            0.9);
}

// A faint step edge (contrast `step`) under Gaussian pixel noise, with exact fields of the edge:
// the length of the detected segments within 1.5 px and 5 deg of it, as a fraction of its length.
static double found_fraction(double step, double noise_sigma, double nfa_sigma, unsigned seed,
                             bool faint_edges = false) {
  const int w = 128, h = 64;
  const Segment truth{8, 30.3, 120, 33.1};
  std::mt19937 rng(seed);
  std::normal_distribution<double> noise(0.0, noise_sigma);
  dlsd::Image<std::uint8_t> img(w, h);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      img(x, y) = std::uint8_t(
          std::clamp(std::lround(100 + (side(truth, x, y) > 0 ? step : 0) + noise(rng)), 0L, 255L));
    }
  dlsd::gt::RasterOptions ro;
  ro.max_dist = 5;
  const auto field = dlsd::gt::rasterize({truth}, w, h, ro);
  dlsd::detector::LineOptions opt;
  opt.nfa_sigma = nfa_sigma;
  opt.faint_edges = faint_edges;
  double len = 0;
  for (const auto& d :
       dlsd::detector::lines_from_fields(img.view(), field.df.view(), field.af.view(), opt).lines)
    if (std::max(point_line_dist(d.x1, d.y1, truth), point_line_dist(d.x2, d.y2, truth)) < 1.5 &&
        angle_diff_deg(d, truth) < 5)
      len += d.length();
  return len / truth.length();
}

TEST(FieldsToLines, BlurredNfaImageValidatesFaintEdgesUnderNoise) {
  // The reference validates on the raw image: noise scatters the 2x2 gradient angles and a faint
  // true edge fails the NFA. With the default blur (nfa_sigma) it passes in almost every noise
  // draw. (Measured, 30 draws, contrast 14, noise sigma 12: 8 raw, 29 blurred. The threshold
  // follows the blur with faint_edges, so noise-free faint edges pass: FaintStepBetweenPixels.)
  const double blur = dlsd::detector::LineOptions{}.nfa_sigma;
  int raw = 0, blurred = 0;
  for (unsigned seed = 0; seed < 30; ++seed) {
    raw += found_fraction(14, 12, 0.0, seed) > 0.8;
    blurred += found_fraction(14, 12, blur, seed) > 0.8;
  }
  EXPECT_GE(blurred, 27);
  EXPECT_LE(raw, 12);
  // Clean edges pass either way.
  EXPECT_GT(found_fraction(40, 0, 0.0, 0), 0.95);
  EXPECT_GT(found_fraction(40, 0, blur, 0), 0.95);
}

TEST(FieldsToLines, BlurredNfaImageStillRejectsPureNoise) {
  // Blurring correlates neighbouring gradient angles, which the a-contrario count assumes
  // independent: the fields of a line over pure noise must still be rejected, at every blur
  // the option allows in practice, and with the threshold scaled by the blur (faint_edges; at 2 px
  // without its 1 px floor on the gain, noise 20 seeds 5 and 7 pass).
  for (const bool faint : {false, true})
    for (double s : {0.0, 0.8, 1.2, 2.0})
      for (unsigned seed = 0; seed < 10; ++seed)
        for (double n : {2.0, 6.0, 20.0})
          EXPECT_EQ(found_fraction(0, n, s, seed, faint), 0.0)
              << s << " " << seed << " " << n << " " << faint;
}

// A noise-free step of 10 (15, 40) grey levels exactly between columns 40 and 41, with exact
// fields of it in the pixel-centre frame (the line at x = 40.5). The 0.8 px blur leaves its
// gradient gaussian_step_gain = 0.50 of the raw one: 5.0 for 10 levels, under LSD's rho = 5.2,
// so the blur's validation alone loses the 10-level step (as LSD at scale 0.8 loses it); with
// faint_edges rho follows the blur (2.6) and it is found over its length, and so it is by
// default: 67 px is under faint_min_length, but its faint score clears faint_min_score (a clean
// step: aligned over its length). (faint_edges' other half, the move of
// the rectangles onto the gradient windows, is tested in lsd_float_field and by the 10-level
// rectangles of test_long_edges, where the model's 1 px rectangles need it.)
TEST(FieldsToLines, FaintStepBetweenPixels) {
  const int w = 96, h = 80;
  for (const int contrast : {10, 15, 40}) {
    dlsd::Image<std::uint8_t> img(w, h, 100);
    for (int y = 0; y < h; ++y)
      for (int x = 41; x < w; ++x) img(x, y) = std::uint8_t(100 + contrast);
    const Segments truth{{40.5, 6, 40.5, 73}};
    dlsd::gt::RasterOptions ro;
    ro.max_dist = 5;
    const auto field = dlsd::gt::rasterize(truth, w, h, ro);
    auto found = [&](const dlsd::detector::LineOptions& opt) {
      double len = 0;
      for (const auto& d :
           dlsd::detector::lines_from_fields(img.view(), field.df.view(), field.af.view(), opt).lines)
        if (std::fabs(d.x1 - 40.5) < 1 && std::fabs(d.x2 - 40.5) < 1) len += d.length();
      return len / truth[0].length();
    };
    dlsd::detector::LineOptions opt;
    EXPECT_GT(found(opt), 0.9) << contrast;  // the defaults
    dlsd::detector::LineOptions blur_only = opt;
    blur_only.faint_min_length = 0, blur_only.faint_min_score = 0;
    if (contrast == 10)
      EXPECT_EQ(found(blur_only), 0.0);
    else
      EXPECT_GT(found(blur_only), 0.9) << contrast;
    opt.faint_edges = true;
    EXPECT_GT(found(opt), 0.9) << contrast;
  }
  // The move onto the windows: half a pixel for pixel-centre fields, none for fields in pytlsd's
  // frame (the line on column 41's window already), none by default.
  dlsd::detector::LineOptions opt;
  EXPECT_EQ(opt.nfa_offset(), 0.0);
  opt.faint_edges = true;
  EXPECT_EQ(opt.nfa_offset(), 0.5);
  opt.frame_offset = 0.5;
  EXPECT_EQ(opt.nfa_offset(), 0.0);
  // The gain is what the blur does to a unit step: the largest difference of adjacent pixels.
  dlsd::Image<std::uint8_t> step(16, 4, 0);
  for (int y = 0; y < 4; ++y)
    for (int x = 8; x < 16; ++x) step(x, y) = 200;
  for (const double s : {0.5, 0.8, 2.0}) {
    const auto b = dlsd::gaussian_blur(step.view(), s);
    double m = 0;
    for (int x = 1; x < 16; ++x) m = std::max(m, double(b(x, 2) - b(x - 1, 2)));
    EXPECT_NEAR(m / 200, dlsd::gaussian_step_gain(s), 1e-6) << s;
  }
  EXPECT_NEAR(dlsd::gaussian_step_gain(0.8), 0.4987, 1e-4);
  EXPECT_EQ(dlsd::gaussian_step_gain(0), 1.0);
}

// A noise-free vertical step of 10 grey levels between columns c - 1 and c, rows [y0, y1], in a
// w x h image, with exact fields of it: the faint validation's score of what comes back there.
static std::vector<std::pair<Segment, double>> faint_step(int w, int h, int c, double y0, double y1,
                                                          const dlsd::detector::LineOptions& opt,
                                                          bool defer = false,
                                                          dlsd::detector::FieldLines* all = nullptr,
                                                          dlsd::detector::Frame* frame = nullptr) {
  dlsd::Image<std::uint8_t> img(w, h, 100);
  for (int y = 0; y < h; ++y)
    for (int x = c; x < w; ++x) img(x, y) = 110;
  dlsd::gt::RasterOptions ro;
  ro.max_dist = 5;
  const auto field = dlsd::gt::rasterize({{c - 0.5, y0, c - 0.5, y1}}, w, h, ro);
  dlsd::detector::Frame f = dlsd::detector::make_frame(img.view(), field.df.view(), field.af.view(), opt);
  dlsd::detector::FieldLines fl = dlsd::detector::lines_from_frame(f, field.df.view(), opt, defer);
  std::vector<std::pair<Segment, double>> out;
  for (std::size_t i = 0; i < fl.lines.size(); ++i)
    if (std::fabs(fl.lines[i].x1 - (c - 0.5)) < 1 && std::fabs(fl.lines[i].x2 - (c - 0.5)) < 1)
      out.push_back({fl.lines[i], fl.nfa[i]});
  if (all) *all = std::move(fl);
  if (frame) *frame = std::move(f), frame->gray = {};  // rescore reads the NFA gradients only
  return out;
}

// faint_min_score is a score at the input's resolution (detector::faint_min_score_at). Its model,
// the evidence of a clean edge grows with its length: the same 10-level step drawn at twice the
// size scores what the threshold's formula predicts from the small one's score, within 1.
TEST(FaintMinScore, IsAScoreAtTheInputResolution) {
  using dlsd::detector::faint_min_score_at;
  EXPECT_EQ(faint_min_score_at(30, 1600, 1200, 1600, 1200), 30.0);  // native
  EXPECT_EQ(faint_min_score_at(0, 1600, 1200, 1000, 750), 0.0);     // off stays off
  const double nt_in = dlsd::lsd::log_tests(1600, 1200), nt = dlsd::lsd::log_tests(1000, 750);
  EXPECT_NEAR(nt_in, 2.5 * std::log10(1600.0 * 1200) + std::log10(11.0), 1e-12);
  EXPECT_NEAR(faint_min_score_at(30, 1600, 1200, 1000, 750), 0.625 * (30 + nt_in) - nt, 1e-9);
  EXPECT_NEAR(faint_min_score_at(30, 1600, 1200, 1000, 750), 13.49, 0.01);
  // 4000 x 3000 through max_side 1000: the formula gives -3.5, the texture floor 10; a threshold
  // under the floor stays itself.
  EXPECT_LT(0.25 * (30 + dlsd::lsd::log_tests(4000, 3000)) - nt, 0.0);
  EXPECT_EQ(faint_min_score_at(30, 4000, 3000, 1000, 750), 10.0);
  EXPECT_EQ(faint_min_score_at(5, 4000, 3000, 1000, 750), 5.0);
  dlsd::detector::LineOptions opt;
  opt.faint_min_score = 1e-9;  // every faint short step, with its score
  const auto small = faint_step(160, 120, 80, 30, 90, opt), big = faint_step(320, 240, 160, 60, 180, opt);
  ASSERT_EQ(small.size(), 1u);
  ASSERT_EQ(big.size(), 1u);
  EXPECT_GT(big[0].second, small[0].second + 20);
  // The big one's score, seen at the small size, is the small one's.
  const double s = 0.5, at_small = s * (big[0].second + dlsd::lsd::log_tests(320, 240)) -
                                   dlsd::lsd::log_tests(160, 120);
  EXPECT_NEAR(at_small, small[0].second, 1.5) << big[0].second << " " << small[0].second;
}

// lines_from_frame(defer_short_faint): a short faint segment under faint_min_score is kept,
// marked deferred, and every other line is the same as without; kept_after_rescore keeps a
// deferred line only on a final score above epsilon, the rest always.
TEST(FaintMinScore, DeferredShortSegmentsAreAddedAndJudgedOnTheirFinalScore) {
  dlsd::detector::LineOptions opt;
  opt.faint_min_score = 1e-9;
  const auto found = faint_step(160, 120, 80, 30, 90, opt);
  ASSERT_EQ(found.size(), 1u);
  opt.faint_min_score = found[0].second + 1;  // just out of reach
  dlsd::detector::FieldLines plain, deferred;
  dlsd::detector::Frame frame;
  EXPECT_TRUE(faint_step(160, 120, 80, 30, 90, opt, false, &plain).empty());
  const auto kept = faint_step(160, 120, 80, 30, 90, opt, true, &deferred, &frame);
  ASSERT_EQ(kept.size(), 1u);
  EXPECT_EQ(kept[0].second, found[0].second);
  EXPECT_TRUE(plain.deferred.empty());
  ASSERT_EQ(deferred.deferred.size(), deferred.lines.size());
  Segments others;
  for (std::size_t i = 0; i < deferred.lines.size(); ++i) {
    if (deferred.deferred[i]) {
      EXPECT_NEAR(deferred.lines[i].x1, 79.5, 1.0);
    } else {
      others.push_back(deferred.lines[i]);
    }
  }
  ASSERT_EQ(others.size(), plain.lines.size());
  for (std::size_t i = 0; i < others.size(); ++i) {
    EXPECT_EQ(others[i].x1, plain.lines[i].x1);
    EXPECT_EQ(others[i].y1, plain.lines[i].y1);
    EXPECT_EQ(others[i].x2, plain.lines[i].x2);
    EXPECT_EQ(others[i].y2, plain.lines[i].y2);
  }
  // Unmoved, a deferred line is counted again under the rule, which its candidate did not pass.
  const std::vector<double> final_score = dlsd::detector::rescore(frame, deferred, deferred.lines, opt);
  for (std::size_t i = 0; i < deferred.lines.size(); ++i) {
    EXPECT_EQ(dlsd::detector::kept_after_rescore(deferred, i, final_score), !deferred.deferred[i]);
    if (!deferred.deferred[i]) {
      EXPECT_EQ(final_score[i], deferred.nfa[i]);
    }
  }
  std::vector<double> score(deferred.lines.size(), 5.0);
  for (std::size_t i = 0; i < score.size(); ++i)
    EXPECT_TRUE(dlsd::detector::kept_after_rescore(deferred, i, score));
  std::fill(score.begin(), score.end(), -1.0);
  for (std::size_t i = 0; i < score.size(); ++i)
    EXPECT_EQ(dlsd::detector::kept_after_rescore(deferred, i, score), !deferred.deferred[i]);
}

TEST(FieldsToLines, RejectsAbsurdOptions) {
  dlsd::detector::LineOptions opt;
  opt.grad_thresh = std::nan("");
  EXPECT_THROW(opt.validate(), dlsd::Error);
  opt.grad_thresh = 6;  // >= r: nothing could ever be defined
  EXPECT_THROW(opt.validate(), dlsd::Error);
  EXPECT_THROW(dlsd::detector::parse_filtering("lenient"), dlsd::Error);
  opt = {};
  for (double s : {-0.1, 10.5, std::nan(""), HUGE_VAL}) {
    opt.nfa_sigma = s;
    EXPECT_THROW(opt.validate(), dlsd::Error) << s;
  }
  opt = {};
  for (double d : {-0.5, 5.5, std::nan("")}) {
    opt.valley_max_df = d;
    EXPECT_THROW(opt.validate(), dlsd::Error) << d;
  }
  opt.valley_max_df = 0;
  EXPECT_NO_THROW(opt.validate());
}

// Two parallel edges of the same polarity (a two-step staircase, as on window frames and kerbs)
// `gap` px apart, with exact fields of both: how many of the two come back within 0.5 px and
// 2 deg, over their length.
static int close_edges_found(double gap, double grad_thresh) {
  const int w = 140, h = 64;
  const Segment a{10, 28.3, 130, 30.1};
  const Segment b{a.x1, a.y1 + gap, a.x2, a.y2 + gap};
  dlsd::Image<std::uint8_t> img(w, h);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x)
      img(x, y) = std::uint8_t(40 + 75 * (side(a, x, y) > 0) + 75 * (side(b, x, y) > 0));
  dlsd::gt::RasterOptions ro;
  ro.max_dist = 5;
  const auto field = dlsd::gt::rasterize({a, b}, w, h, ro);
  dlsd::detector::LineOptions opt;
  opt.grad_thresh = grad_thresh;
  const auto res = dlsd::detector::lines_from_fields(img.view(), field.df.view(), field.af.view(), opt);
  int found = 0;
  for (const Segment& t : {a, b}) {
    double len = 0;
    for (const auto& d : res.lines)
      if (std::max(point_line_dist(d.x1, d.y1, t), point_line_dist(d.x2, d.y2, t)) < 0.5 &&
          angle_diff_deg(d, t) < 2)
        len += d.length();
    found += len > 0.8 * t.length();
  }
  return found;
}

TEST(FieldsToLines, DefaultBandSeparatesCloseParallelEdges) {
  // With the reference's threshold (3: DF < 2 px defined) the bands of two edges 4-5 px apart
  // touch: region growing joins them into one region between the edges, which yields no segment,
  // and both edges are lost. The default band (DF < r - 3.75 = 1.25 px) keeps them apart
  // (docs/detect.md, "Gradient threshold"). Measured: 0 of 2 at threshold 3, 2 of 2 by default,
  // for gaps 4, 4.5 and 5; both find 2 from 5.5 px on. (At 3 px both give one line in between.)
  const double def = dlsd::detector::LineOptions{}.grad_thresh;
  for (double gap : {4.0, 4.5, 5.0}) {
    EXPECT_EQ(close_edges_found(gap, 3.0), 0) << gap;
    EXPECT_EQ(close_edges_found(gap, def), 2) << gap;
  }
  for (double gap : {5.5, 7.0}) {
    EXPECT_EQ(close_edges_found(gap, 3.0), 2) << gap;
    EXPECT_EQ(close_edges_found(gap, def), 2) << gap;
  }
}

// ---- Valley floors (LineOptions::valley_max_df) -------------------------------------------

TEST(ValleyFloor, MinimaAcrossTheLineOutsideTheBandOnly) {
  // A horizontal line (oriented field 0: normal (0, 1)) whose DF is blunt: 1.44 px on its floor,
  // rising 0.6 px a row, at row 20 (a blunt line on a pixel row) and between rows 40 and 41 (on
  // the edge between them: both tie); a plateau of 1.45 px (rows 60-70), whose inside is no floor
  // (its two border rows tie inward and rise outward, as the rows of a line between two rows, and
  // are); a sharp valley (0.3 px) whose floor is in the band; and the ridge (1.3 px, outside the
  // band) between two sharp valleys 4 px apart.
  const int w = 40, h = 100;
  dlsd::Image<float> df(w, h, 5.0f), oriented(w, h, 0.0f);
  auto row = [&](int y, float v) {
    for (int x = 0; x < w; ++x) df(x, y) = std::min(df(x, y), v);
  };
  for (int y = 14; y <= 26; ++y) row(y, float(1.44 + 0.6 * std::abs(y - 20)));
  for (int y = 35; y <= 46; ++y) row(y, float(1.44 + 0.6 * (std::abs(y - 40.5) - 0.5)));
  for (int y = 60; y <= 70; ++y) row(y, 1.45f);
  for (int y = 76; y <= 84; ++y) row(y, float(0.3 + 0.6 * std::abs(y - 80)));
  for (int y = 86; y <= 94; ++y) row(y, float(0.3 + 0.5 * std::min(std::abs(y - 88), std::abs(y - 92))));
  dlsd::detector::LineOptions opt;
  const auto g = dlsd::detector::surrogate_gradient(df.view(), oriented.view(), opt);
  const auto v = dlsd::detector::valley_angle(df.view(), oriented.view(), g.angle.view(), opt.valley_max_df);
  const float nd = float(dlsd::lsd::kNotDef);
  for (int y = 0; y < h; ++y) {
    const bool floor = y == 20 || y == 40 || y == 41 || y == 60 || y == 70;
    for (int x = 0; x < w; ++x) {
      const bool want = floor && x > 0;  // column 0 stays masked
      EXPECT_EQ(v(x, y) != nd, want) << x << ", " << y << ": DF " << df(x, y);
      if (v(x, y) != nd) {
        EXPECT_EQ(v(x, y), oriented(x, y));
      }
    }
  }
  // The band: the sharp floors are defined there (and so not in the valley plane).
  EXPECT_NE(g.angle(5, 80), nd);
  EXPECT_NE(g.angle(5, 88), nd);
  EXPECT_EQ(g.angle(5, 90), nd);  // the ridge is outside it, and no floor
  EXPECT_EQ(opt.valley_max_df, 1.5);
  // Under max_df only: at 1.4 px no floor of 1.44 qualifies.
  const auto none = dlsd::detector::valley_angle(df.view(), oriented.view(), g.angle.view(), 1.4);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) EXPECT_EQ(none(x, y), nd);
}

TEST(ValleyFloor, SecondPassFindsABluntEdgeAndLeavesTheBandsSegments) {
  // The fields of a rectangle, exact but for its top side (y = 20.6), whose DF the "model" left
  // blunt: 1.25 + 0.4 DF, 1.41 px on row 21 and 1.49 on row 20, outside the 1.25 px band and
  // under the filter's 1.5 px. The band has no pixel of that side, so only the valley pass finds
  // it; the other three sides come out of the band as before, bit for bit, and before the valley
  // pass's segments.
  const Poly p{{{30.3, 20.6}, {130.3, 20.6}, {130.3, 90.6}, {30.3, 90.6}}};
  const int w = 160, h = 120;
  const auto img = render(p, w, h);
  const Segments truth = edges(p);
  dlsd::gt::RasterOptions ro;
  ro.max_dist = 5;
  auto field = dlsd::gt::rasterize(truth, w, h, ro);
  const auto top = dlsd::gt::rasterize({truth[0]}, w, h, ro);
  const auto rest = dlsd::gt::rasterize({truth[1], truth[2], truth[3]}, w, h, ro);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x)
      if (top.df(x, y) < rest.df(x, y)) field.df(x, y) = std::min(5.0f, 1.25f + 0.4f * top.df(x, y));
  dlsd::detector::LineOptions off;
  off.valley_max_df = 0;
  const dlsd::detector::LineOptions def;
  const auto a = dlsd::detector::lines_from_fields(img.view(), field.df.view(), field.af.view(), off);
  const auto b = dlsd::detector::lines_from_fields(img.view(), field.df.view(), field.af.view(), def);
  auto found = [&](const Segments& lines, const Segment& t) {
    double len = 0;
    for (const auto& d : lines)
      if (std::max(point_line_dist(d.x1, d.y1, t), point_line_dist(d.x2, d.y2, t)) < 0.75 &&
          angle_diff_deg(d, t) < 1)
        len += d.length();
    return len > 0.8 * t.length();
  };
  EXPECT_FALSE(found(a.lines, truth[0])) << "the band holds no pixel of the blunt side";
  EXPECT_TRUE(found(b.lines, truth[0])) << "the valley pass finds it";
  for (std::size_t i = 1; i < 4; ++i) EXPECT_TRUE(found(a.lines, truth[i]) && found(b.lines, truth[i])) << i;
  ASSERT_GT(b.lines.size(), a.lines.size());
  for (std::size_t i = 0; i < a.lines.size(); ++i) {
    EXPECT_EQ(a.lines[i].x1, b.lines[i].x1);
    EXPECT_EQ(a.lines[i].y1, b.lines[i].y1);
    EXPECT_EQ(a.lines[i].x2, b.lines[i].x2);
    EXPECT_EQ(a.lines[i].y2, b.lines[i].y2);
    EXPECT_EQ(a.nfa[i], b.nfa[i]);
  }
  // Without the image's validation (grad_nfa off) there is no valley pass.
  dlsd::detector::LineOptions fields_only;
  fields_only.grad_nfa = false;
  EXPECT_FALSE(fields_only.valley_pass());
  EXPECT_FALSE(off.valley_pass());
  EXPECT_TRUE(def.valley_pass());
}

// ---- The per-image frame (issue 22) ----------------------------------------------------------

namespace {

struct FrameScene {
  dlsd::Image<std::uint8_t> img;
  dlsd::gt::Raster field;
};

FrameScene frame_scene() {
  Poly p{{{30.2, 20.7}, {130.6, 28.1}, {121.3, 101.9}, {25.8, 90.4}}};
  FrameScene s{render(p, 160, 120), {}};
  dlsd::gt::RasterOptions ro;
  ro.max_dist = 5;
  s.field = dlsd::gt::rasterize(edges(p), 160, 120, ro);
  return s;
}

std::map<std::string, int> planes_made(const FrameScene& s, const dlsd::detector::LineOptions& opt,
                                       double fit_sigma, dlsd::detector::Frame* out = nullptr) {
  std::map<std::string, int> n;
  dlsd::detector::Frame f =
      dlsd::detector::make_frame(s.img.view(), s.field.df.view(), s.field.af.view(), opt, fit_sigma,
                                 [&](const char* name, std::size_t bytes) {
                                   ++n[name];
                                   // Full-size planes: float, or the NFA gradients' 16-bit words.
                                   const std::string nm(name);
                                   const std::size_t per_px =
                                       nm == "nfa_words" || nm == "nfa_faint_words" ? 2 : 4;
                                   EXPECT_EQ(bytes, std::size_t(160 * 120) * per_px) << name;
                                 });
  if (out) *out = std::move(f);
  return n;
}

}  // namespace

TEST(Frame, EachPlaneIsMadeOnce) {
  const FrameScene s = frame_scene();
  dlsd::detector::LineOptions opt;  // grad_nfa, nfa_sigma 0.8
  using M = std::map<std::string, int>;
  dlsd::detector::Frame f;
  // The detector's defaults: the validation blur, its gradient under the two thresholds (the
  // faint one for long segments, faint_min_length; it shares the blur), the valley floor's
  // angles (valley_max_df) and the grad fit's own 0.7 px blur.
  EXPECT_EQ(planes_made(s, opt, 0.7, &f), (M{{"angle", 1},
                                             {"blur", 1},
                                             {"fit_blur", 1},
                                             {"magnitude", 1},
                                             {"nfa_faint_words", 1},
                                             {"nfa_words", 1},
                                             {"oriented", 1},
                                             {"valley_angle", 1}}));
  EXPECT_EQ(f.nfa_faint.image().data, f.nfa.image().data) << "one blur for both gradients";
  EXPECT_FALSE(f.fit_image.empty());
  EXPECT_FALSE(f.fit_reads_nfa_image);
  // One sigma for both: one blur, which the fit then reads.
  EXPECT_EQ(planes_made(s, opt, 0.8, &f), (M{{"angle", 1},
                                             {"blur", 1},
                                             {"magnitude", 1},
                                             {"nfa_faint_words", 1},
                                             {"nfa_words", 1},
                                             {"oriented", 1},
                                             {"valley_angle", 1}}));
  EXPECT_TRUE(f.fit_image.empty());
  // Without the second validation (faint_min_length and faint_min_score 0, or faint_edges: one
  // faint gradient) and the valley pass.
  dlsd::detector::LineOptions no_second = opt;
  no_second.faint_min_length = 0, no_second.faint_min_score = 0, no_second.valley_max_df = 0;
  EXPECT_EQ(planes_made(s, no_second, 0.8, &f),
            (M{{"angle", 1}, {"blur", 1}, {"magnitude", 1}, {"nfa_words", 1}, {"oriented", 1}}));
  EXPECT_TRUE(f.nfa_faint.empty());
  ASSERT_TRUE(f.fit_reads_nfa_image);
  const dlsd::ImageView<const float> fit = f.fit_view();
  EXPECT_EQ(std::vector<float>(fit.data, fit.data + dlsd::gaussian_blur(s.img.view(), 0.8).vec().size()),
            dlsd::gaussian_blur(s.img.view(), 0.8).vec());
  // Without the fit and without grad_nfa: the fields' planes only.
  opt.grad_nfa = false;
  EXPECT_EQ(planes_made(s, opt, -1, &f), (M{{"angle", 1}, {"magnitude", 1}, {"oriented", 1}}));
  EXPECT_TRUE(f.nfa.empty());
  EXPECT_TRUE(f.fit_image.empty());
}

TEST(Frame, GivesWhatEachStageComputedOnItsOwn) {
  // The stages as they ran before the frame: each made its own orientation, and LSD computed the
  // validation gradient from the blurred image itself. The frame must not change a bit.
  const FrameScene s = frame_scene();
  // The defaults, the -nofit reference variant (raw-image validation, threshold 3), no image
  // validation, and faint_edges.
  struct Variant {
    bool gnfa;
    double sigma, thresh;
    bool faint;
  };
  for (const Variant v : {Variant{true, 0.8, 3.75, false}, Variant{true, 0.0, 3.0, false},
                          Variant{false, 0.8, 3.75, false}, Variant{true, 0.8, 3.75, true}}) {
    const bool gnfa = v.gnfa;
    dlsd::detector::LineOptions opt;
    opt.faint_edges = v.faint;
    opt.grad_nfa = gnfa;
    opt.nfa_sigma = v.sigma;
    opt.grad_thresh = v.thresh;
    const dlsd::detector::Frame f =
        dlsd::detector::make_frame(s.img.view(), s.field.df.view(), s.field.af.view(), opt);
    const dlsd::detector::FieldLines got = dlsd::detector::lines_from_frame(f, s.field.df.view(), opt);
    const auto oriented = dlsd::fields::oriented_level_angle(s.field.af.view(), s.img.view(), false);
    EXPECT_EQ(oriented.vec(), f.oriented.vec());
    const auto g = dlsd::detector::surrogate_gradient(s.field.df.view(), oriented.view(), opt);
    const auto blurred = dlsd::gaussian_blur(s.img.view(), gnfa ? opt.nfa_sigma : 0.0);
    dlsd::lsd::Options lo;  // LSD in DeepLSD mode (facts 3.2 step 4)
    lo.variant = dlsd::lsd::Variant::Pytlsd;
    lo.scale = 1.0;
    lo.grad_nfa = gnfa;
    // With faint_edges the validation threshold follows the blur (nfa_gradient_options) and the
    // rectangles move onto the windows (LineOptions::nfa_offset).
    if (gnfa && v.faint) lo.quant *= dlsd::gaussian_step_gain(opt.nfa_sigma);
    const dlsd::lsd::GradientField gf{g.magnitude.view(), g.angle.view(), nullptr, opt.nfa_offset()};
    dlsd::lsd::Result want = dlsd::lsd::detect(blurred.view(), gf, lo);
    if (opt.valley_pass()) {  // LSD again on the valley floor outside the band, appended
      const auto va =
          dlsd::detector::valley_angle(s.field.df.view(), oriented.view(), g.angle.view(), opt.valley_max_df);
      EXPECT_EQ(va.vec(), f.valley_angle.vec());
      dlsd::lsd::GradientField vf = gf;
      vf.angle = va.view();
      const dlsd::lsd::Result more = dlsd::lsd::detect(blurred.view(), vf, lo);
      want.lines.insert(want.lines.end(), more.lines.begin(), more.lines.end());
    }
    ASSERT_GT(got.lsd_count, 3);
    ASSERT_EQ(std::size_t(got.lsd_count), want.lines.size());
    std::size_t k = 0;
    for (const auto& d : want.lines) {
      if (k < got.lines.size() && got.lines[k].x1 == d.seg.x1 && got.lines[k].y2 == d.seg.y2) {
        EXPECT_EQ(got.nfa[k], d.log_nfa);
        EXPECT_EQ(got.lines[k].y1, d.seg.y1);
        EXPECT_EQ(got.lines[k].x2, d.seg.x2);
        ++k;
      }
    }
    EXPECT_EQ(k, got.lines.size()) << "every kept line is one of LSD's, in order";
    // Rescoring on the frame equals LSD's rescoring on the image.
    Segments moved = got.lines;
    for (auto& m : moved) m = {m.x1 + 0.25, m.y1, m.x2 + 0.25, m.y2};
    std::vector<dlsd::lsd::Detection> dets;
    for (std::size_t i = 0; i < moved.size(); ++i)
      dets.push_back({moved[i], got.widths[i], got.precisions[i], 0});
    EXPECT_EQ(dlsd::detector::rescore(f, got, moved, opt), dlsd::lsd::rescore(blurred.view(), gf, dets, lo));
  }
}
