#include "dlsd/eval/distances.hpp"

#include <algorithm>
#include <cmath>

namespace dlsd::eval {
namespace {

double norm2(double x, double y) {
  return std::sqrt(x * x + y * y);
}

// 1-D coordinate of the projection of p on segment s (0 at s0, 1 at s1) and the distance of p to
// the infinite line, computed in the reference's operation order (project_point_to_line).
struct Projection {
  double t, dist;
};
Projection project(const Segment& s, double px, double py) {
  const double dx = s.x2 - s.x1, dy = s.y2 - s.y1;
  const double n = norm2(dx, dy);
  const double t = ((px - s.x1) * dx + (py - s.y1) * dy) / (n * n);
  const double qx = s.x1 + t * dx, qy = s.y1 + t * dy;
  return {t, norm2(qx - px, qy - py)};
}

// get_segment_overlap: sorted (lo, hi) intersected with [0, 1].
double overlap_1d(double t0, double t1) {
  const double lo = std::min(t0, t1), hi = std::max(t0, t1);
  if (!(hi > 0) || !(lo < 1)) return 0.0;
  return std::min(hi, 1.0) - std::max(lo, 0.0);
}

}  // namespace

Matrix structural_distance(const Segments& a, const Segments& b) {
  Matrix d(Eigen::Index(a.size()), Eigen::Index(b.size()));
  for (std::size_t i = 0; i < a.size(); ++i) {
    for (std::size_t j = 0; j < b.size(); ++j) {
      const Segment &A = a[i], &B = b[j];
      const double d00 = norm2(A.x1 - B.x1, A.y1 - B.y1), d11 = norm2(A.x2 - B.x2, A.y2 - B.y2);
      const double d01 = norm2(A.x1 - B.x2, A.y1 - B.y2), d10 = norm2(A.x2 - B.x1, A.y2 - B.y1);
      d(Eigen::Index(i), Eigen::Index(j)) = std::min(d00 + d11, d01 + d10) / 2;
    }
  }
  return d;
}

Matrix overlap_on_first(const Segments& a, const Segments& b) {
  Matrix o(Eigen::Index(a.size()), Eigen::Index(b.size()));
  for (std::size_t i = 0; i < a.size(); ++i)
    for (std::size_t j = 0; j < b.size(); ++j)
      o(Eigen::Index(i), Eigen::Index(j)) =
          overlap_1d(project(a[i], b[j].x1, b[j].y1).t, project(a[i], b[j].x2, b[j].y2).t);
  return o;
}

double pair_symmetric_overlap(const Segment& a, const Segment& b) {
  const double o1 = overlap_1d(project(a, b.x1, b.y1).t, project(a, b.x2, b.y2).t);
  const double o2 = overlap_1d(project(b, a.x1, a.y1).t, project(b, a.x2, a.y2).t);
  return (o1 + o2) / 2;
}

Matrix symmetric_overlap(const Segments& a, const Segments& b) {
  Matrix o(Eigen::Index(a.size()), Eigen::Index(b.size()));
  for (std::size_t i = 0; i < a.size(); ++i)
    for (std::size_t j = 0; j < b.size(); ++j)
      o(Eigen::Index(i), Eigen::Index(j)) = pair_symmetric_overlap(a[i], b[j]);
  return o;
}

Matrix orthogonal_distance(const Segments& a, const Segments& b, double min_overlap) {
  const Eigen::Index na = Eigen::Index(a.size()), nb = Eigen::Index(b.size());
  Matrix d(na, nb), o1(na, nb), o2(na, nb);
  for (Eigen::Index i = 0; i < na; ++i) {
    const Segment& A = a[std::size_t(i)];
    for (Eigen::Index j = 0; j < nb; ++j) {
      const Segment& B = b[std::size_t(j)];
      const Projection pb0 = project(A, B.x1, B.y1), pb1 = project(A, B.x2, B.y2);
      const Projection pa0 = project(B, A.x1, A.y1), pa1 = project(B, A.x2, A.y2);
      // (line_dists2 + line_dists1^T) / 2 in the reference.
      d(i, j) = ((pb0.dist + pb1.dist) + (pa0.dist + pa1.dist)) / 2;
      o1(i, j) = overlap_1d(pb0.t, pb1.t);
      o2(i, j) = overlap_1d(pa0.t, pa1.t);
    }
  }
  if (d.size() == 0) return d;
  const double dmax = d.maxCoeff();
  for (Eigen::Index i = 0; i < na; ++i)
    for (Eigen::Index j = 0; j < nb; ++j)
      if (std::min(o1(i, j), o2(i, j)) < min_overlap) d(i, j) = dmax;
  return d;
}

double pair_angle(const Segment& a, const Segment& b) {
  auto unit = [](const Segment& s) {
    const double dx = s.x2 - s.x1, dy = s.y2 - s.y1, n = norm2(dx, dy) + 1e-8;
    return Eigen::Vector2d(dx / n, dy / n);
  };
  return std::acos(std::min(1.0, std::abs(unit(a).dot(unit(b)))));
}

Matrix angular_distance(const Segments& a, const Segments& b) {
  Matrix ang(Eigen::Index(a.size()), Eigen::Index(b.size()));
  for (std::size_t i = 0; i < a.size(); ++i)
    for (std::size_t j = 0; j < b.size(); ++j) ang(Eigen::Index(i), Eigen::Index(j)) = pair_angle(a[i], b[j]);
  return ang;
}

}  // namespace dlsd::eval
