// Homography adaptation: aggregation rules on controlled per-warp detections (median, the
// "fewer than half of the warps" rule, circular angles) and the whole pipeline with LSD on a
// synthetic image with known lines.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <opencv2/imgproc.hpp>
#include <random>

#include "dlsd/error.hpp"
#include "dlsd/gt/ha.hpp"

namespace {

using namespace dlsd::gt;
using dlsd::Segment;
using dlsd::Segments;
constexpr double kPi = std::numbers::pi;

Segment jitter(const Segment& s, std::mt19937& rng, double sigma) {
  std::normal_distribution<double> n(0, sigma);
  return {s.x1 + n(rng), s.y1 + n(rng), s.x2 + n(rng), s.y2 + n(rng)};
}

TEST(Median, NumpySemantics) {
  std::vector<float> v{3, 1, 2};
  EXPECT_EQ(median(v), 2.0f);
  v = {4, 1, 3, 2};
  EXPECT_EQ(median(v), 2.5f);
  // Near the seam: {0.01, 0.02, pi - 0.01} -> shifted {0.01, 0.02, -0.01} -> 0.01.
  std::vector<float> a{0.01f, 0.02f, float(kPi - 0.01)};
  EXPECT_NEAR(circular_median(a), 0.01, 1e-6);
  // Away from it: plain median.
  a = {1.0f, 1.2f, 2.0f};
  EXPECT_NEAR(circular_median(a), 1.2, 1e-6);
  // Majority just below pi: result stays in [0, pi) near pi.
  a = {float(kPi - 0.02), float(kPi - 0.01), 0.01f};
  EXPECT_NEAR(circular_median(a), kPi - 0.01, 1e-5);
}

class Aggregate : public ::testing::Test {
 protected:
  static constexpr int W = 160, H = 120, N = 40;
  HaOptions opt;
  std::vector<Homography> Hs;
  void SetUp() override {
    opt.num_warps = N;
    opt.seed = 3;
    opt.threads = 2;
    Hs = sample_warps(W, H, opt);
  }
};

TEST_F(Aggregate, MedianPresenceAndCircularAngles) {
  const Segment a{20, 20, 140, 25};   // in every warp, jittered
  const Segment b{20, 60, 140, 60};   // in 40 % of the warps: must vanish
  const Segment c{20, 90, 140, 100};  // in 60 %: must stay
  const Segment d{70, 45, 150, 45};   // horizontal, its per-warp angle flips between ~0 and ~pi
  std::mt19937 rng(5);
  std::vector<Segments> segs(N);
  for (int i = 0; i < N; ++i) {
    segs[i].push_back(jitter(a, rng, 0.3));
    if (i % 5 < 2) segs[i].push_back(b);
    if (i % 5 < 3) segs[i].push_back(c);
    const double tilt = (i % 2 ? 1 : -1) * 0.4;  // about +-0.005 rad
    segs[i].push_back({d.x1, d.y1 - tilt, d.x2, d.y2 + tilt});
  }
  const GtFields g = aggregate(segs, Hs, W, H, opt);
  ASSERT_EQ(g.df.width(), W);
  // The identity warp sees everything.
  EXPECT_GE(g.count(80, 60), 1);
  EXPECT_LE(g.count(80, 60), N);
  int checked = 0;
  for (int y = 10; y < 110; ++y)
    for (int x = 40; x < 60; ++x) {
      if (g.count(x, y) < N / 2) continue;
      // Line a: median of jittered copies within 0.5 px of the true distance.
      const double da = std::abs((a.y2 - a.y1) * (x - a.x1) - (a.x2 - a.x1) * (y - a.y1)) / a.length();
      if (da < 4) {
        EXPECT_NEAR(g.df(x, y), da, 0.5) << x << "," << y;
        ++checked;
      }
    }
  EXPECT_GT(checked, 100);
  // b is absent: on it the DF is the distance to the nearest other line (>= 10 px away).
  for (int x = 30; x < 60; ++x) EXPECT_GT(g.df(x, 60), 5.0f) << x;
  // c is present.
  for (int x = 30; x < 130; x += 7) {
    const double yc = 90 + (x - 20) * 10.0 / 120;
    EXPECT_LT(g.df(x, int(std::lround(yc))), 0.7f) << x;
  }
  // d: angles near 0 and near pi aggregate to ~0 (or ~pi), never to the middle.
  for (int x = 80; x < 140; x += 5)
    for (int y : {43, 45, 47}) {
      const double av = g.af(x, y);
      EXPECT_LT(std::min(av, kPi - av), 0.05) << x << "," << y << " af " << av;
    }
}

TEST_F(Aggregate, CountsAndHits) {
  std::vector<Segments> segs(N, Segments{{10, 60, 150, 60}});
  const GtFields g = aggregate(segs, Hs, W, H, opt);
  // Hits = warps that saw the pixel and have DF < 1: on the line that is every seeing warp.
  for (int x = 20; x < 140; x += 10) EXPECT_EQ(g.hits(x, 60), g.count(x, 60));
  for (int x = 20; x < 140; x += 10) EXPECT_EQ(g.hits(x, 30), 0);
  // The count is the number of warps whose eroded visibility mask covers the pixel; the image
  // border is not eroded, so the identity warp always counts.
  for (std::uint8_t c : g.count.vec()) EXPECT_GE(c, 1);
  EXPECT_THROW(aggregate(std::vector<Segments>(N - 1), Hs, W, H, opt), dlsd::Error);
}

TEST_F(Aggregate, CountIsTheSumOfErodedWarpMasks) {
  // Oracle: whole-image masks from warp_valid_mask (round(H p) inside <=> the nearest warp of
  // ones by H^-1), eroded with OpenCV in one piece; aggregate() works in bands with halos.
  const GtFields g = aggregate(std::vector<Segments>(N), Hs, W, H, opt);
  const cv::Mat kernel = cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(6, 6));
  cv::Mat sum(H, W, CV_32S, cv::Scalar(0));
  for (const Homography& Hm : Hs) {
    auto m = warp_valid_mask(W, H, Hm.inverse(), W, H);
    cv::Mat mm(H, W, CV_8UC1, m.data()), er, er32;
    cv::erode(mm, er, kernel);
    er.convertTo(er32, CV_32S);
    sum += er32;
  }
  int diff = 0;
  for (int y = 0; y < H; ++y)
    for (int x = 0; x < W; ++x) diff += std::abs(sum.at<int>(y, x) - int(g.count(x, y)));
  // Ties exactly at .5 may round differently: allow a handful of pixel-warps.
  EXPECT_LE(diff, 5);
  EXPECT_LT(g.count(0, 0), N);  // corners are not seen by every warp
}

// Anti-aliased polygon: pixel (x, y) covers [x - 0.5, x + 0.5]^2 (integer pixel centres).
dlsd::Image<std::uint8_t> render(const std::vector<std::pair<double, double>>& poly, int w, int h) {
  auto inside = [&](double px, double py) {
    bool in = false;
    for (std::size_t i = 0, j = poly.size() - 1; i < poly.size(); j = i++) {
      const auto [xi, yi] = poly[i];
      const auto [xj, yj] = poly[j];
      if ((yi > py) != (yj > py) && px < (xj - xi) * (py - yi) / (yj - yi) + xi) in = !in;
    }
    return in;
  };
  dlsd::Image<std::uint8_t> img(w, h);
  constexpr int S = 8;
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      int n = 0;
      for (int sy = 0; sy < S; ++sy)
        for (int sx = 0; sx < S; ++sx) n += inside(x - 0.5 + (sx + 0.5) / S, y - 0.5 + (sy + 0.5) / S);
      img(x, y) = std::uint8_t(std::lround(40 + 160.0 * n / (S * S)));
    }
  return img;
}

struct PolygonError {
  int n = 0;
  double mean_abs = 0, mean_signed = 0, within = 0;
  float af_edge0 = 0, af_truth0 = 0;
};

// HA of an anti-aliased quadrilateral against the true distance to its edges, at pixels with
// true DF < 4 seen by at least half of the warps and away from the corners.
PolygonError polygon_error(const Detector& det, int num_warps) {
  const int W = 200, H = 150;
  const std::vector<std::pair<double, double>> poly{
      {40.3, 30.7}, {165.2, 42.1}, {150.6, 120.4}, {55.1, 110.2}};
  const auto img = render(poly, W, H);
  Segments edges;
  for (std::size_t i = 0; i < poly.size(); ++i) {
    const auto [x1, y1] = poly[i];
    const auto [x2, y2] = poly[(i + 1) % poly.size()];
    edges.push_back({x1, y1, x2, y2});
  }
  HaOptions opt;
  opt.num_warps = num_warps;
  opt.seed = 1;
  opt.threads = 2;
  const GtFields g = homography_adaptation(img.view(), det, opt);
  const auto truth = rasterize(edges, W, H, RasterOptions{});
  PolygonError r;
  for (int y = 0; y < H; ++y)
    for (int x = 0; x < W; ++x) {
      const double t = truth.df(x, y);
      if (t >= 4 || g.count(x, y) < num_warps / 2) continue;
      bool near_corner = false;
      for (auto [px, py] : poly) near_corner |= std::hypot(x - px, y - py) < 8;
      if (near_corner) continue;
      const double e = g.df(x, y) - t;
      r.mean_abs += std::abs(e);
      r.mean_signed += e;
      r.within += std::abs(e) < 0.5;
      ++r.n;
    }
  if (r.n) r.mean_abs /= r.n, r.mean_signed /= r.n, r.within /= r.n;
  r.af_edge0 = g.af(100, 36);
  r.af_truth0 = angle_mod_pi(edges[0].angle());
  return r;
}

void expect_accurate(const PolygonError& r, const char* name) {
  std::printf(
      "detector %s: %d pixels with d < 4, mean |error| %.3f px (signed %.3f), %.1f %% within 0.5 px\n", name,
      r.n, r.mean_abs, r.mean_signed, 100.0 * r.within);
  ASSERT_GT(r.n, 1000);
  EXPECT_LT(r.mean_abs, 0.25) << name;
  EXPECT_GT(r.within, 0.95) << name;
  EXPECT_NEAR(r.af_edge0, r.af_truth0, 0.05) << name;
}

TEST(HomographyAdaptation, SyntheticPolygonDefaultDetector) {
  expect_accurate(polygon_error(default_detector(), 40), default_detector_name());
}

TEST(HomographyAdaptation, SyntheticPolygonOpenCvLsd) {
  expect_accurate(polygon_error(opencv_detector(), 40), "opencv");
}

}  // namespace
