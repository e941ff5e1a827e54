// Readers for ../shared/data/refine-reference (see its README) and small geometry helpers.
#pragma once

#include <algorithm>
#include <cmath>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "dlsd/io/number_rows.hpp"
#include "dlsd/refine/vp.hpp"
#include "dlsd/segment.hpp"
#include "support/test_paths.hpp"

namespace dlsd::test {

inline std::string ref_dir(const std::string& c) {
  return shared_data() + "/refine-reference/" + c;
}

// Rows of whitespace-separated numbers; '#' lines skipped (dlsd/io/number_rows.hpp).
inline std::vector<std::vector<double>> read_rows(const std::string& path) {
  return io::read_number_rows(path);
}

inline Segments read_segs(const std::string& path) {
  Segments s;
  for (auto& r : read_rows(path)) s.push_back({r.at(0), r.at(1), r.at(2), r.at(3)});
  return s;
}

inline std::vector<double> read_col(const std::string& path, std::size_t col = 0) {
  std::vector<double> v;
  for (auto& r : read_rows(path)) v.push_back(r.at(col));
  return v;
}

inline std::vector<int> read_labels(const std::string& path) {
  std::vector<int> v;
  for (double d : read_col(path)) v.push_back(int(d));
  return v;
}

inline std::vector<refine::Vp> read_vps(const std::string& path) {
  std::vector<refine::Vp> v;
  for (auto& r : read_rows(path)) v.push_back({r.at(0), r.at(1), r.at(2)});
  return v;
}

// Largest endpoint coordinate difference, endpoint order ignored (the README's spread measure).
inline double seg_diff(const Segment& a, const Segment& b) {
  auto m4 = [](double p, double q, double r, double s) {
    return std::max({std::abs(p), std::abs(q), std::abs(r), std::abs(s)});
  };
  const double same = m4(a.x1 - b.x1, a.y1 - b.y1, a.x2 - b.x2, a.y2 - b.y2);
  const double swap = m4(a.x1 - b.x2, a.y1 - b.y2, a.x2 - b.x1, a.y2 - b.y1);
  return std::min(same, swap);
}

// Mean distance of a's endpoints to the infinite line through b.
inline double perp_dist(const Segment& a, const Segment& b) {
  const double L = b.length();
  auto d = [&](double x, double y) {
    return std::abs((b.x2 - b.x1) * (b.y1 - y) - (b.x1 - x) * (b.y2 - b.y1)) / L;
  };
  return 0.5 * (d(a.x1, a.y1) + d(a.x2, a.y2));
}

// Angle in degrees between the rays K^-1 a and K^-1 b (homogeneous pixels), sign-free.
inline double vp_angle_deg(const refine::Vp& a, const refine::Vp& b, double f, double px, double py) {
  auto ray = [&](const refine::Vp& v) {
    std::array<double, 3> r{(v[0] - px * v[2]) / f, (v[1] - py * v[2]) / f, v[2]};
    const double n = std::sqrt(r[0] * r[0] + r[1] * r[1] + r[2] * r[2]);
    return std::array<double, 3>{r[0] / n, r[1] / n, r[2] / n};
  };
  const auto ra = ray(a), rb = ray(b);
  const double c = std::abs(ra[0] * rb[0] + ra[1] * rb[1] + ra[2] * rb[2]);
  return std::acos(std::min(1.0, c)) * 180.0 / M_PI;
}

// Shift along the normal by d px and rotate by a degrees about the shifted midpoint.
inline Segment perturb(const Segment& s, double d, double a_deg) {
  const double L = s.length(), th = s.angle() + a_deg * M_PI / 180;
  const double nx = -(s.y2 - s.y1) / L, ny = (s.x2 - s.x1) / L;
  const double mx = 0.5 * (s.x1 + s.x2) + d * nx, my = 0.5 * (s.y1 + s.y2) + d * ny;
  return {mx - 0.5 * L * std::cos(th), my - 0.5 * L * std::sin(th), mx + 0.5 * L * std::cos(th),
          my + 0.5 * L * std::sin(th)};
}

// Distance of a point to the infinite line through `l`, and the larger of a segment's two end
// distances to the line of `truth`.
inline double dist_to_line(double x, double y, const Segment& l) {
  const double L = l.length();
  return std::abs((l.x2 - l.x1) * (l.y1 - y) - (l.x1 - x) * (l.y2 - l.y1)) / L;
}
inline double max_end_dist(const Segment& a, const Segment& truth) {
  return std::max(dist_to_line(a.x1, a.y1, truth), dist_to_line(a.x2, a.y2, truth));
}

}  // namespace dlsd::test
