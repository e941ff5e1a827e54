#include "dlsd/gt/paint.hpp"

#include <algorithm>
#include <cmath>

namespace dlsd::gt {
namespace {

// Signed distance of (x, y) to the boundary of the convex polygon p: negative inside.
double signed_distance(const ConvexPolygon& p, double x, double y) {
  const std::size_t n = p.v.size();
  double area2 = 0;
  for (std::size_t i = 0; i < n; ++i) area2 += p.v[i].x * p.v[(i + 1) % n].y - p.v[(i + 1) % n].x * p.v[i].y;
  const double s = area2 > 0 ? 1 : -1;
  double d = -1e300;
  for (std::size_t i = 0; i < n; ++i) {
    const Point2 &a = p.v[i], &b = p.v[(i + 1) % n];
    const double ex = b.x - a.x, ey = b.y - a.y, len = std::hypot(ex, ey);
    if (!(len > 0)) continue;
    d = std::max(d, -s * (ex * (y - a.y) - ey * (x - a.x)) / len);
  }
  return d;
}

}  // namespace

void paint_convex_polygons(Image<float>& img, const std::vector<ConvexPolygon>& polys) {
  for (const ConvexPolygon& p : polys) {
    if (p.v.size() < 3) continue;
    double minx = 1e300, maxx = -1e300, miny = 1e300, maxy = -1e300;
    for (const Point2& q : p.v) {
      minx = std::min(minx, q.x), maxx = std::max(maxx, q.x);
      miny = std::min(miny, q.y), maxy = std::max(maxy, q.y);
    }
    const int x0 = std::max(0, int(std::floor(minx)) - 1),
              x1 = std::min(img.width() - 1, int(std::ceil(maxx)) + 1);
    const int y0 = std::max(0, int(std::floor(miny)) - 1),
              y1 = std::min(img.height() - 1, int(std::ceil(maxy)) + 1);
    for (int y = y0; y <= y1; ++y)
      for (int x = x0; x <= x1; ++x) {
        const double d = signed_distance(p, x, y);
        if (d > 0.75) continue;  // a pixel's farthest point is sqrt(2) / 2 from its centre
        double cov = 1;
        if (d > -0.75) {
          constexpr int kS = 16;
          int in = 0;
          for (int sy = 0; sy < kS; ++sy)
            for (int sx = 0; sx < kS; ++sx)
              in += signed_distance(p, x - 0.5 + (sx + 0.5) / kS, y - 0.5 + (sy + 0.5) / kS) < 0;
          cov = double(in) / (kS * kS);
        }
        img(x, y) = float(img(x, y) * (1 - cov) + p.value * cov);
      }
  }
}

}  // namespace dlsd::gt
