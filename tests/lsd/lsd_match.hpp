// Segment-set comparison used by the LSD oracle tests and the benchmark (issue 3 criteria):
// a reference segment r has a counterpart s when both endpoints of r lie within `orth_tol` of
// the line through s and each endpoint of r is within `end_tol` of an endpoint of s (either
// pairing).
#pragma once

#include <algorithm>
#include <cmath>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "dlsd/segment.hpp"

namespace dlsd::lsd::test {

struct RefLine {
  Segment seg;
  double width = 0, p = 0, log_nfa = 0;
};

// Reads "x1 y1 x2 y2 width p -log10(NFA)" lines ('#' starts a comment). Empty on failure.
inline std::vector<RefLine> read_ref(const std::string& path, bool* ok = nullptr) {
  std::ifstream in(path);
  if (ok) *ok = bool(in);
  std::vector<RefLine> out;
  std::string line;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#') continue;
    std::istringstream s(line);
    RefLine r;
    if (s >> r.seg.x1 >> r.seg.y1 >> r.seg.x2 >> r.seg.y2 >> r.width >> r.p >> r.log_nfa) out.push_back(r);
  }
  return out;
}

inline double orth_dist(const Segment& s, double px, double py) {
  const double dx = s.x2 - s.x1, dy = s.y2 - s.y1, len = std::hypot(dx, dy);
  if (len <= 0) return std::hypot(px - s.x1, py - s.y1);
  return std::fabs((px - s.x1) * dy - (py - s.y1) * dx) / len;
}

// Largest endpoint distance under the better pairing of endpoints.
inline double endpoint_dist(const Segment& a, const Segment& b) {
  const double d1 = std::max(std::hypot(a.x1 - b.x1, a.y1 - b.y1), std::hypot(a.x2 - b.x2, a.y2 - b.y2));
  const double d2 = std::max(std::hypot(a.x1 - b.x2, a.y1 - b.y2), std::hypot(a.x2 - b.x1, a.y2 - b.y1));
  return std::min(d1, d2);
}

inline bool counterpart(const Segment& r, const Segment& s, double orth_tol, double end_tol) {
  return std::max(orth_dist(s, r.x1, r.y1), orth_dist(s, r.x2, r.y2)) <= orth_tol &&
         endpoint_dist(r, s) <= end_tol;
}

// Fraction of `a` that has a counterpart in `b` (1 when a is empty).
inline double matched_fraction(const std::vector<Segment>& a, const std::vector<Segment>& b,
                               double orth_tol = 1.0, double end_tol = 2.0) {
  if (a.empty()) return 1.0;
  std::size_t hit = 0;
  for (const Segment& r : a)
    for (const Segment& s : b)
      if (counterpart(r, s, orth_tol, end_tol)) {
        ++hit;
        break;
      }
  return double(hit) / double(a.size());
}

// Fraction of `a` with a segment of `b` identical to `tol` (same endpoint order).
inline double identical_fraction(const std::vector<Segment>& a, const std::vector<Segment>& b,
                                 double tol = 1e-3) {
  if (a.empty()) return 1.0;
  std::size_t hit = 0;
  for (const Segment& r : a)
    for (const Segment& s : b)
      if (std::fabs(r.x1 - s.x1) <= tol && std::fabs(r.y1 - s.y1) <= tol && std::fabs(r.x2 - s.x2) <= tol &&
          std::fabs(r.y2 - s.y2) <= tol) {
        ++hit;
        break;
      }
  return double(hit) / double(a.size());
}

}  // namespace dlsd::lsd::test
