#include "dlsd/train/synthetic.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <opencv2/imgproc.hpp>

#include "dlsd/gt/paint.hpp"
#include "dlsd/gt/rasterize.hpp"

namespace dlsd::train {
namespace {

constexpr double kPi = std::numbers::pi;

struct Draw {
  std::vector<gt::ConvexPolygon> polys;
  Segments edges;
  double background = 0;
};

void add_polygon(Draw& d, gt::ConvexPolygon p) {
  for (std::size_t i = 0; i < p.v.size(); ++i) {
    const Point2 &a = p.v[i], &b = p.v[(i + 1) % p.v.size()];
    d.edges.push_back({a.x, a.y, b.x, b.y});
  }
  d.polys.push_back(std::move(p));
}

// Non-overlapping convex polygons (one per cell of a random grid), so every edge is visible.
Draw polygons(int size, std::mt19937_64& rng) {
  auto U = [&](double a, double b) { return std::uniform_real_distribution<double>(a, b)(rng); };
  Draw d;
  d.background = U(0, 255);
  const int cells = 1 + int(rng() % 4);  // 1 to 4 cells a side: polygons of size/8 to size
  const double c = double(size) / cells;
  for (int i = 0; i < cells; ++i)
    for (int j = 0; j < cells; ++j) {
      if (rng() % 5 == 0) continue;
      const int n = 3 + int(rng() % 5);
      const double cx = (i + 0.5) * c + U(-0.1, 0.1) * c, cy = (j + 0.5) * c + U(-0.1, 0.1) * c;
      const double r = U(0.2, 0.38) * c, a0 = U(0, 2 * kPi);
      double value;
      do value = U(0, 255);
      while (std::fabs(value - d.background) < 12);  // a visible contrast
      gt::ConvexPolygon p{{}, value};
      for (int k = 0; k < n; ++k) {
        const double a = a0 + 2 * kPi * k / n;
        p.v.push_back({cx + r * std::cos(a), cy + r * std::sin(a)});
      }
      add_polygon(d, std::move(p));
    }
  return d;
}

// Parallel bars (Stripes) or the dark/bright squares of a checkerboard at a random angle and
// period, over a region larger than the image. Only the bright squares are drawn: their
// neighbours are all dark, so every drawn edge is a visible step and none is drawn twice.
Draw pattern(int size, bool checker, std::mt19937_64& rng) {
  auto U = [&](double a, double b) { return std::uniform_real_distribution<double>(a, b)(rng); };
  Draw d;
  const double lo = U(0, 160), hi = std::min(255.0, lo + U(15, 220));
  d.background = lo;
  const double period = U(6, size / 2.0), ang = U(0, kPi), ca = std::cos(ang), sa = std::sin(ang);
  const double half = size * 0.75, cx = size / 2.0 + U(-period, period), cy = size / 2.0 + U(-period, period);
  auto at = [&](double u, double v) { return Point2{cx + u * ca - v * sa, cy + u * sa + v * ca}; };
  const int n = int(std::ceil(half / period));
  for (int i = -n; i < n; ++i)
    for (int j = checker ? -n : 0; j < (checker ? n : 1); ++j) {
      if (((i + j) % 2 + 2) % 2 == 0) continue;
      const double u0 = i * period, v0 = checker ? j * period : -half, v1 = checker ? v0 + period : half;
      const double w = checker ? period : period * U(0.3, 0.7);
      add_polygon(d, {{at(u0, v0), at(u0 + w, v0), at(u0 + w, v1), at(u0, v1)}, hi});
    }
  return d;
}

}  // namespace

SyntheticScene synthetic_scene(int size, float max_dist, std::mt19937_64& rng) {
  auto U = [&](double a, double b) { return std::uniform_real_distribution<double>(a, b)(rng); };
  SyntheticScene sc;
  sc.kind = SyntheticKind(rng() % 3);
  Draw d = sc.kind == SyntheticKind::Polygons ? polygons(size, rng)
                                              : pattern(size, sc.kind == SyntheticKind::Checkerboard, rng);
  Image<float> f(size, size, float(d.background));
  gt::paint_convex_polygons(f, d.polys);
  cv::Mat m(size, size, CV_32FC1, f.data());
  const double blur = U(0, 1.5);
  if (blur > 0.3) cv::GaussianBlur(m, m, cv::Size(0, 0), blur);
  std::normal_distribution<double> noise(0, U(0, 8));
  sc.example.image = Image<std::uint8_t>(size, size);
  for (int y = 0; y < size; ++y)
    for (int x = 0; x < size; ++x)
      sc.example.image(x, y) = std::uint8_t(std::clamp(std::lround(f(x, y) + noise(rng)), 0L, 255L));
  const gt::Raster r = gt::rasterize(d.edges, size, size, {double(max_dist), gt::AngleMode::Segment});
  sc.example.df = r.df;
  sc.example.af = r.af;
  sc.example.valid = Image<std::uint8_t>(size, size, 1);
  sc.edges = std::move(d.edges);
  return sc;
}

}  // namespace dlsd::train
