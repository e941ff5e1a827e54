// LSD on synthetic scenes with known answers (issue 3): step edges, rotated rectangles and thin
// bars rendered with exact area coverage (pixel (x, y) = square [x-0.5, x+0.5] x [y-0.5, y+0.5],
// so edges have known positions in pixel-centre coordinates); pure noise (the a-contrario
// guarantee: about NFA <= 1 false detection per image); 90-degree rotation; DeepLSD mode on a
// distance/angle field built from known segments.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <random>

#include "dlsd/error.hpp"
#include "dlsd/lsd/lsd.hpp"
#include "lsd_match.hpp"

using namespace dlsd;
using namespace dlsd::lsd;

namespace {

constexpr double kPi = 3.14159265358979323846;

struct Poly {
  std::vector<Point2> v;  // convex, any orientation
  bool inside(double x, double y) const {
    int sign = 0;
    for (std::size_t i = 0; i < v.size(); ++i) {
      const Point2 a = v[i], b = v[(i + 1) % v.size()];
      const double c = (b.x - a.x) * (y - a.y) - (b.y - a.y) * (x - a.x);
      const int s = c > 0 ? 1 : (c < 0 ? -1 : 0);
      if (s != 0 && sign != 0 && s != sign) return false;
      if (s != 0) sign = s;
    }
    return true;
  }
};

// Background `bg`, each polygon filled with `fg`, 8x8 supersampling per pixel.
Image<float> render(int w, int h, const std::vector<Poly>& polys, float bg, float fg) {
  Image<float> im(w, h, bg);
  constexpr int ss = 8;
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      int hit = 0;
      for (int j = 0; j < ss; ++j)
        for (int i = 0; i < ss; ++i) {
          const double px = x - 0.5 + (i + 0.5) / ss, py = y - 0.5 + (j + 0.5) / ss;
          for (const Poly& p : polys)
            if (p.inside(px, py)) {
              ++hit;
              break;
            }
        }
      im(x, y) = bg + (fg - bg) * float(hit) / float(ss * ss);
    }
  return im;
}

Poly rect_poly(double cx, double cy, double len, double wid, double ang) {
  const double c = std::cos(ang), s = std::sin(ang);
  Poly p;
  for (const auto& [a, b] : std::array<std::pair<double, double>, 4>{{{-1, -1}, {1, -1}, {1, 1}, {-1, 1}}})
    p.v.push_back({cx + a * len / 2 * c - b * wid / 2 * s, cy + a * len / 2 * s + b * wid / 2 * c});
  return p;
}

std::vector<Segment> edges(const Poly& p) {
  std::vector<Segment> e;
  for (std::size_t i = 0; i < p.v.size(); ++i) {
    const Point2 a = p.v[i], b = p.v[(i + 1) % p.v.size()];
    e.push_back({a.x, a.y, b.x, b.y});
  }
  return e;
}

double angle_diff_deg(const Segment& a, const Segment& b) {
  double d = std::fmod(std::fabs(a.angle() - b.angle()), kPi);
  return std::min(d, kPi - d) * 180.0 / kPi;
}

// The detection closest to the expected segment `e`: both its endpoints within `end_tol` of
// e's (either pairing), its direction within 0.5 degrees.
void expect_found(const Result& r, const Segment& e, double end_tol, const std::string& what) {
  double best = 1e9;
  const Detection* hit = nullptr;
  for (const Detection& d : r.lines) {
    const double de = dlsd::lsd::test::endpoint_dist(d.seg, e);
    if (de < best) best = de, hit = &d;
  }
  ASSERT_NE(hit, nullptr) << what << ": no detection at all";
  EXPECT_LE(best, end_tol) << what << ": expected (" << e.x1 << "," << e.y1 << ")-(" << e.x2 << "," << e.y2
                           << "), nearest (" << hit->seg.x1 << "," << hit->seg.y1 << ")-(" << hit->seg.x2
                           << "," << hit->seg.y2 << ")";
  EXPECT_LE(angle_diff_deg(hit->seg, e), 0.5) << what;
}

Options centre(Options o) {
  o.coords = Coords::PixelCenter;
  return o;
}

}  // namespace

TEST(LsdSynthetic, VerticalStepEdge) {
  // Columns 0..99 dark, 100..199 bright: the edge is the line x = 99.5, y from -0.5 to 199.5.
  Image<float> im(200, 200, 40.f);
  for (int y = 0; y < 200; ++y)
    for (int x = 100; x < 200; ++x) im(x, y) = 200.f;
  for (const Options& o : {centre(Options{}), centre(pytlsd_options())}) {
    Options o1 = o;
    o1.scale = 1.0;
    for (const Options& oo : {o, o1}) {
      const Result r = detect(im.view(), oo);
      ASSERT_EQ(r.lines.size(), 1u) << "scale " << oo.scale;
      const Segment s = r.lines[0].seg;
      EXPECT_NEAR(s.x1, 99.5, 0.05);
      EXPECT_NEAR(s.x2, 99.5, 0.05);
      // The segment spans the image but for the border rows where the 2x2 gradient is undefined
      // or one-sided: one gradient row (1 / scale px) at each end, plus the half pixel to the border.
      const double tol = 0.5 + 1.0 / oo.scale;
      EXPECT_NEAR(std::min(s.y1, s.y2), -0.5, tol) << "scale " << oo.scale;
      EXPECT_NEAR(std::max(s.y1, s.y2), 199.5, tol) << "scale " << oo.scale;
      EXPECT_GT(r.lines[0].log_nfa, 100);
    }
  }
}

TEST(LsdSynthetic, RotatedRectangles) {
  for (const double deg : {0.0, 7.0, 22.5, 30.0, 45.0, 63.0, 90.0, 121.0, 160.0}) {
    const Poly p = rect_poly(128.3, 121.7, 150, 80, deg * kPi / 180);
    const Image<float> im = render(256, 256, {p}, 60.f, 190.f);
    for (const Options& o : {centre(Options{}), centre(pytlsd_options())}) {
      const Result r = detect(im.view(), o);
      // LSD stops about one pixel short of a corner, where the gradient turns.
      for (const Segment& e : edges(p))
        expect_found(
            r, e, 2.0,
            "rectangle at " + std::to_string(deg) + " deg, variant " + std::to_string(int(o.variant)));
      EXPECT_LE(r.lines.size(), 6u) << deg;
    }
  }
}

TEST(LsdSynthetic, ThinBarGivesBothEdges) {
  // A 4 px wide bright bar at 17 degrees: two opposite edges, 4 px apart, both found.
  const Poly p = rect_poly(100, 100, 160, 4, 17 * kPi / 180);
  const Image<float> im = render(200, 200, {p}, 50.f, 220.f);
  const Result r = detect(im.view(), centre(Options{}));
  const auto e = edges(p);
  expect_found(r, e[0], 2.0, "bar side 1");
  expect_found(r, e[2], 2.0, "bar side 2");
}

TEST(LsdSynthetic, NoiseGivesAlmostNothing) {
  std::mt19937 rng(7);
  std::normal_distribution<float> g(128.f, 25.f);
  std::size_t total = 0;
  for (int k = 0; k < 6; ++k) {
    Image<float> im(256, 256);
    for (std::size_t i = 0; i < im.size(); ++i) im.data()[i] = std::clamp(g(rng), 0.f, 255.f);
    total += detect(im.view()).lines.size() + detect(im.view(), pytlsd_options()).lines.size();
  }
  // The expected number of false detections is below 1 per image and variant (epsilon = 1).
  EXPECT_LE(total, 3u);
}

TEST(LsdSynthetic, Rotation90RotatesTheResult) {
  std::vector<Poly> polys = {rect_poly(90, 80, 100, 40, 0.3), rect_poly(190, 170, 90, 50, -0.7),
                             rect_poly(80, 200, 60, 30, 1.2)};
  const Image<float> im = render(280, 260, polys, 70.f, 200.f);
  // Rotate clockwise: new(x', y') = old(x, y) with x' = H-1-y, y' = x (size H x W).
  const int W = im.width(), H = im.height();
  Image<float> rot(H, W);
  for (int y = 0; y < H; ++y)
    for (int x = 0; x < W; ++x) rot(H - 1 - y, x) = im(x, y);
  for (const Options& o : {centre(Options{}), centre(pytlsd_options())}) {
    const Result a = detect(im.view(), o), b = detect(rot.view(), o);
    std::vector<Segment> sa, sb;
    for (const auto& d : a.lines) sa.push_back({H - 1 - d.seg.y1, d.seg.x1, H - 1 - d.seg.y2, d.seg.x2});
    for (const auto& d : b.lines) sb.push_back(d.seg);
    ASSERT_GE(sa.size(), 10u);
    EXPECT_GE(dlsd::lsd::test::matched_fraction(sa, sb), 0.9);
    EXPECT_GE(dlsd::lsd::test::matched_fraction(sb, sa), 0.9);
  }
}

TEST(LsdSynthetic, DeepLsdModeRecoversFieldSegments) {
  // DF = distance to the nearest segment (clamped projection), AF = its direction; the
  // surrogate gradient of DeepLSD (facts 3.2): magnitude max(5 - DF, 0), NOTDEF where the
  // magnitude is below 3 and on row 0 / column 0. Level-line angle = segment direction.
  const std::vector<Segment> segs = {{30, 40, 170, 60}, {40, 170, 110, 90}, {140, 100, 150, 180}};
  const int w = 200, h = 200;
  Image<float> mag(w, h), ang(w, h);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      double best = 1e9, dir = 0;
      for (const Segment& s : segs) {
        const double dx = s.x2 - s.x1, dy = s.y2 - s.y1, l2 = dx * dx + dy * dy;
        const double t = std::clamp(((x - s.x1) * dx + (y - s.y1) * dy) / l2, 0.0, 1.0);
        const double d = std::hypot(x - (s.x1 + t * dx), y - (s.y1 + t * dy));
        if (d < best) best = d, dir = std::atan2(dy, dx);
      }
      const double m = std::max(5.0 - std::min(best, 5.0), 0.0);
      mag(x, y) = float(m);
      ang(x, y) = (m < 3 || x == 0 || y == 0) ? kNotDef : float(dir);
    }
  for (const bool with_image : {false, true}) {
    Options o = pytlsd_options(with_image);
    Image<float> img(w, h, 0.f);
    if (with_image) {  // the segments drawn as 3 px bright bars: real gradients on both sides
      std::vector<Poly> bars;
      for (const Segment& s : segs) bars.push_back(rect_poly(s.mid().x, s.mid().y, s.length(), 3, s.angle()));
      img = render(w, h, bars, 40.f, 220.f);
    }
    const Result r = detect(img.view(), GradientField{mag.view(), ang.view()}, o);
    // The DF <= 2 band is a capsule: the region, hence the segment, extends up to 2 px past the
    // ends; the centre line is the segment itself.
    for (const Segment& s : segs) {
      double best = 1e9;
      const Detection* hit = nullptr;
      for (const Detection& d : r.lines)
        if (double e = dlsd::lsd::test::endpoint_dist(d.seg, s); e < best) best = e, hit = &d;
      ASSERT_NE(hit, nullptr);
      EXPECT_LE(best, 2.5) << "grad_nfa " << with_image;
      EXPECT_LE(dlsd::lsd::test::orth_dist(s, hit->seg.x1, hit->seg.y1), 0.5);
      EXPECT_LE(dlsd::lsd::test::orth_dist(s, hit->seg.x2, hit->seg.y2), 0.5);
      EXPECT_LE(angle_diff_deg(hit->seg, s), 0.5);
    }
    if (!with_image) {
      EXPECT_EQ(r.lines.size(), segs.size());
    }
    // rescore measures a detection as detect did (oracle: its own log_nfa) and a moved one
    // where it lies now: 8 px off its line, on no aligned gradient, it is no longer significant.
    const std::vector<double> again = rescore(img.view(), GradientField{mag.view(), ang.view()}, r.lines, o);
    ASSERT_EQ(again.size(), r.lines.size());
    std::vector<Detection> off = r.lines;
    for (std::size_t i = 0; i < r.lines.size(); ++i) {
      EXPECT_NEAR(again[i], r.lines[i].log_nfa, 1e-9 * std::max(1.0, r.lines[i].log_nfa)) << i;
      const Segment& q = r.lines[i].seg;
      const double nx = -(q.y2 - q.y1) / q.length(), ny = (q.x2 - q.x1) / q.length();
      off[i].seg = {q.x1 + 8 * nx, q.y1 + 8 * ny, q.x2 + 8 * nx, q.y2 + 8 * ny};
    }
    const std::vector<double> moved = rescore(img.view(), GradientField{mag.view(), ang.view()}, off, o);
    for (std::size_t i = 0; i < moved.size(); ++i) EXPECT_LT(moved[i], 0.0) << i;
  }
}

TEST(LsdSynthetic, ValidatesInputs) {
  Image<float> im(32, 32, 0.f);
  Options o;
  o.scale = std::nan("");
  EXPECT_THROW(detect(im.view(), o), Error);
  o = Options{};
  o.ang_th = 0;
  EXPECT_THROW(detect(im.view(), o), Error);
  o = Options{};
  o.n_bins = 0;
  EXPECT_THROW(detect(im.view(), o), Error);
  im(3, 3) = std::nanf("");
  EXPECT_THROW(detect(im.view()), Error);
  Image<float> mag(32, 32, 1.f), ang(31, 32, 0.f), img(32, 32, 0.f);
  EXPECT_THROW(detect(img.view(), GradientField{mag.view(), ang.view()}, pytlsd_options()), Error);
  Image<float> ang2(32, 32, 0.f), small(16, 16, 0.f);
  EXPECT_THROW(detect(small.view(), GradientField{mag.view(), ang2.view()}, pytlsd_options(true)), Error);
  mag(1, 1) = -1.f;
  EXPECT_THROW(detect(img.view(), GradientField{mag.view(), ang2.view()}, pytlsd_options()), Error);
  EXPECT_TRUE(detect(Image<float>(1, 1, 0.f).view()).lines.empty());
  EXPECT_TRUE(detect(Image<float>(40, 40, 9.f).view()).lines.empty());  // flat: nothing
}

TEST(LsdSynthetic, ThreadsGiveTheSameResult) {
  const Image<float> im = render(300, 200, {rect_poly(150, 100, 200, 90, 0.4)}, 30.f, 210.f);
  Options o1 = Options{}, o4 = Options{};
  o4.threads = 4;
  const Result a = detect(im.view(), o1), b = detect(im.view(), o4);
  ASSERT_EQ(a.lines.size(), b.lines.size());
  for (std::size_t i = 0; i < a.lines.size(); ++i) {
    EXPECT_EQ(a.lines[i].seg.x1, b.lines[i].seg.x1);
    EXPECT_EQ(a.lines[i].log_nfa, b.lines[i].log_nfa);
  }
}

// The float path sub-samples the float rows directly, the 8-bit path a double copy: both must
// give the same result bit for bit, and the float path must still reject NaN / infinity
// anywhere (vector lanes and the row tail).
TEST(LsdSynthetic, FloatAndByteInputsAgreeAndNonFiniteIsRejected) {
  const Image<float> im = render(203, 150, {rect_poly(100, 75, 120, 60, 0.7)}, 20.f, 220.f);
  Image<std::uint8_t> im8(im.width(), im.height());
  Image<float> imq(im.width(), im.height());
  for (int y = 0; y < im.height(); ++y)
    for (int x = 0; x < im.width(); ++x) {
      im8(x, y) = std::uint8_t(std::lround(std::clamp(im(x, y), 0.f, 255.f)));
      imq(x, y) = float(im8(x, y));
    }
  const Result a = detect(imq.view()), b = detect(ImageView<const std::uint8_t>(im8.view()));
  Detector det;
  const Result c = det.detect(imq.view());
  ASSERT_GE(a.lines.size(), 4u);
  ASSERT_EQ(a.lines.size(), b.lines.size());
  ASSERT_EQ(a.lines.size(), c.lines.size());
  for (std::size_t i = 0; i < a.lines.size(); ++i) {
    EXPECT_EQ(a.lines[i].seg.x1, b.lines[i].seg.x1);
    EXPECT_EQ(a.lines[i].seg.y2, b.lines[i].seg.y2);
    EXPECT_EQ(a.lines[i].log_nfa, b.lines[i].log_nfa);
    EXPECT_EQ(a.lines[i].log_nfa, c.lines[i].log_nfa);
  }
  for (const int x : {5, 202}) {  // a vector lane, the tail of a 203-wide row
    Image<float> bad = imq;
    bad(x, 70) = x == 5 ? -std::numeric_limits<float>::infinity() : std::nanf("");
    EXPECT_THROW(detect(bad.view()), Error) << x;
    EXPECT_THROW(det.detect(bad.view()), Error) << x;
  }
}
